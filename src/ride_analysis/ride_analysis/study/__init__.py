"""Design studies: vehicles x roads x speeds x designs as Dask tasks (``ridecomfort study``).

The SPEC and its checks are :mod:`.spec`, the tasks :mod:`.tasks`, running them and the
outputs :mod:`.run`, the figures :mod:`.plots`.

A SPEC (YAML) names the product to compute (keys: :data:`SPEC_KEYS`)::

    vehicles:                       # files, or a base file with parameter variations
      - emorv.yaml
      - {base: emorv.yaml, vary: {body_mass: [380.0, 420.0, 500.0]}, label: payload}
    roads: [iso:B, iso:C, measured.txt]     # ISO 8608 classes or profile files
    speeds_kmh: [10, 20, 30, 40]
    designs: [reference, quarter_car, optimum, reoptimize]
    method: frequency               # or time (with seeds: [0, 1, 2] and time: {fs_hz, duration_s})
    optimizer: {speed_kmh: 30, road: iso:C, grid: 12}    # the design point and optimiser settings

Paths are relative to the SPEC's directory. ``vary`` is a full factorial over its keys (names
of :data:`halfcar_model.vehicle.PARAMETERS`); ``set`` fixes parameters of the base.

Designs: ``reference`` (the vehicle as its file says), ``quarter_car`` and ``optimum`` (the
quarter-car route and the half-car optimum of ``ridecomfort optimize`` at the design point:
``optimizer.road`` at ``optimizer.speed_kmh``, default iso:C at 30 km/h), ``reoptimize`` (the
half-car optimum of the same optimiser on each road of the study, at the design speed). Every
design is then evaluated in every cell (road x speed) exactly as the CLI evaluates it:

* ``method: frequency``: the optimiser's batched frequency-domain evaluation, all designs of a
  vehicle at once per road and speed; a cell's values are those of
  ``ridecomfort optimize --vehicle V --road R --speed-kmh S`` for its design (its ``reference``
  entry for the reference; ``response`` gives the same RMS values of a design's vehicle file),
  the objective against the vehicle's reference in the same cell;
* ``method: time``: a time-domain ride per design, speed and seed (``ridecomfort simulate``:
  :func:`ride_analysis.summaries.simulate_ride`), the objective against the reference design's
  ride on the same road.

Tasks: one optimisation per vehicle (design point) and per vehicle x road (``reoptimize``),
and one evaluation task per vehicle x road (per vehicle x road x speed in the time domain)
that depends on them. Each finished task is saved at once under ``DIR/parts/`` by a key
hashed from its inputs; ``--resume`` loads those and computes only the missing ones. The
results are the same numbers wherever the tasks run (:mod:`ride_analysis.cluster`).
"""
