"""How large one road may be.

The synthesis and the profile reader refuse a larger one before anything is allocated, and
:mod:`road_profile.roads`, which calls both, checks it first.
"""

#: Most samples of one road (8 bytes each, a few copies while it is made).
MAX_ROAD_SAMPLES = 200_000_000
