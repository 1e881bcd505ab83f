"""Identification from recorded drives as ``ridecomfort identify`` runs it.

It is the method chosen by what is known of the road (its profile, its class, or nothing:
road-free), and the vehicle file of the identified values.

The methods are :mod:`.output_error` (over the road), :mod:`.class_fit` (its class only) and
:mod:`ride_analysis.roadfree`; this module only picks one and reads the drives it needs.
"""

from __future__ import annotations

from halfcar_model.vehicle import SUSPENSION_NAMES

from .identification import FIT_BAND, ClassIdentification, RoadFreeIdentification, RoadIdentification

#: What :func:`identify_drives` returns: one result type per method.
DriveIdentification = RoadIdentification | ClassIdentification | RoadFreeIdentification

#: What the vehicle file's header says a road-free identification was made over.
ROAD_FREE_OVER = 'any road (road-free)'


def identify_drives(vehicle, drives, road=None, parameters=SUSPENSION_NAMES, band=FIT_BAND,
                    processing: dict | None = None, wheel_sensors: str = 'auto', fit_gains: bool = True,
                    gain_tolerance: float | None = None) -> DriveIdentification:
    """Identify ``parameters`` of ``vehicle`` (the initial values) from ``drives``.

    ``drives`` are pairs of (bag path, speed in km/h or None: from the bag). ``road`` (a
    :class:`road_profile.roads.RoadSource`): a profile file (processed with the keyword arguments
    ``processing`` of :func:`road_profile.roads.profile_road`) gives the output-error fit over it,
    ``iso:CLASS`` the less accurate fit with a free road level, None the road-free fit from the
    wheels' sensors (``wheel_sensors``, ``fit_gains``, ``gain_tolerance`` of
    :func:`~ride_analysis.roadfree.identify_road_free`); ``band``: the fit band, Hz.
    """
    if road is None:
        from .roadfree import check_road_free_parameters, identify_road_free
        from .wheel_drive import read_wheel_drive

        names = check_road_free_parameters(vehicle, parameters)
        wheel = [read_wheel_drive(path, speed, wheel_sensors) for path, speed in drives]
        return identify_road_free(vehicle, wheel, names, band, fit_gains, gain_tolerance)
    from .class_fit import identify_class_only
    from .measured_drive import load_road, read_drive
    from .model_response import check_parameters
    from .output_error import identify

    names = check_parameters(vehicle, parameters)
    profile = load_road(road, processing)
    measured = [read_drive(path, speed) for path, speed in drives]
    if profile is None:
        return identify_class_only(vehicle, road.what, measured, names, band)
    return identify(vehicle, profile, measured, names, band)


def write_identified_vehicle(path, result: DriveIdentification,
                             road_source: str | None, based_on: str,
                             made_by: str = 'ridecomfort identify') -> str:
    """Write ``result``'s identified vehicle as a vehicle file at ``path``.

    The header says how it was made (``made_by``, over ``road_source``, the ``--road`` text, or any
    road when None; ``based_on`` names the initial vehicle file) and the changes found.
    """
    from halfcar_model.vehicle import vehicle_yaml

    changes = ', '.join(f'{n} {result.change_percent[n]:+.2f} %' for n in result.parameters)
    header = (
        f'Identified by {made_by} from {len(result.drives)} drive(s) over '
        f'{road_source or ROAD_FREE_OVER} ({result.method_description}):\n{changes}.\nBased on '
        f'{based_on}; SI units, axle values.'
    )
    with open(path, 'w', encoding='utf-8') as out:
        out.write(vehicle_yaml(result.identified_vehicle, header))
    return str(path)
