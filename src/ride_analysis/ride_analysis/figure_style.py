"""The look every figure of the suite shares (the report's, the study's, the fleet's).

One colour per design and one matplotlib style, so a design looks the same in every figure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

#: One colour per design in every figure (Okabe-Ito, colour-blind safe).
COLORS = {'reference': '#222222', 'quarter_car': '#E69F00', 'optimum': '#0072B2'}
DPI = 120
#: The matplotlib rc settings every figure is drawn with (``matplotlib.rc_context``).
STYLE: dict[RcKeyType, Any] = {
    'font.size': 10, 'axes.titlesize': 11, 'axes.labelsize': 10, 'legend.fontsize': 9,
    'xtick.labelsize': 9, 'ytick.labelsize': 9, 'figure.titlesize': 12,
    'axes.grid': True, 'grid.alpha': 0.35, 'grid.linewidth': 0.6, 'axes.axisbelow': True,
    'axes.spines.top': False, 'axes.spines.right': False,
    'lines.linewidth': 1.6, 'legend.framealpha': 0.92, 'legend.edgecolor': '0.8',
    'savefig.dpi': DPI, 'figure.dpi': DPI, 'path.simplify': True, 'path.simplify_threshold': 0.5,
    'agg.path.chunksize': 20000, 'hatch.linewidth': 0.8, 'font.family': 'DejaVu Sans',
}
