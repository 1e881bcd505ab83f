"""The designs the report compares, how it names them, and the files it writes for them.

The computation, the figures and the document all read these.
"""

DESIGNS = ('reference', 'quarter_car', 'optimum')
DESIGN_LABELS = {'reference': 'reference (vehicle file)', 'quarter_car': 'quarter-car route',
                 'optimum': 'half-car optimum'}
#: Time histories (Figure 10): the designs simulated (all three, for the table) and plotted.
TD_DESIGNS = DESIGNS
TD_PLOTTED = ('reference', 'optimum')
#: Frequencies of the |H| table (``ridecomfort frf --freqs``), Hz.
FRF_TABLE_HZ = (1.0, 2.0, 5.0, 10.0)
#: The design vehicle files written next to the report.
DESIGN_FILES = {'quarter_car': 'vehicle_quarter_car.yaml', 'optimum': 'vehicle_optimum.yaml'}
