"""Units the suite converts between: driving speed in km/h (what users give) and m/s (what the physics uses)."""

#: m/s per km/h.
MS_PER_KMH = 1.0 / 3.6


def from_kmh(speed_kmh):
    """km/h -> m/s (scalars or arrays)."""
    return speed_kmh * MS_PER_KMH


def to_kmh(speed_ms):
    """m/s -> km/h (scalars or arrays)."""
    return speed_ms / MS_PER_KMH
