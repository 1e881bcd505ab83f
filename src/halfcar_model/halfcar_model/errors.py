"""The error of a vehicle file or parameter set that cannot be used.

Its own module because the vehicle table (:mod:`halfcar_model.vehicle`) and the nonlinear
elements (:mod:`halfcar_model.elements`) both raise it, and the vehicle reads the elements.
"""


class VehicleFileError(ValueError):
    """A vehicle file or parameter set that cannot be used; the message is one line."""
