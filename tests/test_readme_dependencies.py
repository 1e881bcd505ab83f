"""The README's package table says what each package.xml declares.

The "depends on" column of every ``src/<package>/`` row lists, from that package's
``package.xml`` (``depend`` and ``exec_depend``): the suite packages, then ``rclpy``, then the
Python packages (the ``python3-*`` rosdep keys without the prefix), as
``road_profile; rclpy; numpy, scipy`` (``—`` for none). Message packages and pip-only modules
are left to package.xml. The packages are every ``src/*/package.xml``, so a new package needs
its row.
"""

from __future__ import annotations

from pathlib import Path
import re
import xml.etree.ElementTree as ET

ROOT = Path(__file__).resolve().parents[1]
ROW = re.compile(r'^\|\s*`src/([A-Za-z0-9_]+)/`\s*\|.*\|\s*(.*?)\s*\|\s*$')


def manifests() -> dict[str, ET.Element]:
    """package name -> the root of its package.xml, for every package under src/."""
    roots = (ET.parse(path).getroot() for path in sorted((ROOT / 'src').glob('*/package.xml')))
    return {root.findtext('name').strip(): root for root in roots}


def expected_column(root: ET.Element, suite: set[str]) -> str:
    declared = {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    groups = (sorted(declared & suite), ['rclpy'] if 'rclpy' in declared else [],
              sorted(d.removeprefix('python3-') for d in declared if d.startswith('python3-')))
    return '; '.join(', '.join(group) for group in groups if group) or '—'


def readme_columns() -> dict[str, str]:
    """package -> the README table's "depends on" text (backquotes dropped)."""
    rows = {}
    for line in (ROOT / 'README.md').read_text(encoding='utf-8').splitlines():
        match = ROW.match(line)
        if match:
            rows[match.group(1)] = match.group(2).replace('`', '')
    return rows


def test_every_package_has_a_row_whose_dependencies_are_its_package_xml():
    packages = manifests()
    assert {'ridecomfort', 'ridecomfort_ros', 'ride_bag'} <= set(packages)     # the glob found them
    readme = readme_columns()
    wrong = {name: (readme.get(name), expected_column(root, set(packages)))
             for name, root in packages.items() if readme.get(name) != expected_column(root, set(packages))}
    assert not wrong, 'README "depends on" (says, package.xml says): ' + '; '.join(
        f'{name}: {says!r} -> write {want!r}' for name, (says, want) in sorted(wrong.items()))


def test_the_column_takes_suite_packages_rclpy_and_python_keys_only():
    root = ET.fromstring('<package format="3"><name>x</name><exec_depend>rclpy</exec_depend>'
                         '<exec_depend>sensor_msgs</exec_depend><depend>b</depend><exec_depend>a</exec_depend>'
                         '<exec_depend>python3-scipy</exec_depend><exec_depend>python3-numpy</exec_depend>'
                         '<test_depend>python3-pytest</test_depend><test_depend>c</test_depend></package>')
    assert expected_column(root, {'a', 'b', 'c', 'x'}) == 'a, b; rclpy; numpy, scipy'
    assert expected_column(ET.fromstring('<package><exec_depend>std_msgs</exec_depend></package>'), {'a'}) == '—'
    line = '| `src/road_profile/` | ISO 8608 | `ride_bag`; rclpy; numpy, scipy |'
    assert ROW.match(line).group(1) == 'road_profile'
