"""The ``ridecomfort`` verbs, one module each.

Each module's ``register(subparsers)`` adds the verb's parser; its handler is a thin call into
the libraries.
"""

#: The built-in verbs, name -> the one line ``ridecomfort --help`` shows (without importing
#: the verbs' modules: a command imports its own verb only).
VERBS = {
    'bag': 'analyse rosbag2 (MCAP) bags: ISO 2631 results from a recorded seat IMU',
    'evaluate': 'ISO 2631-1 evaluation of an acceleration time series (CSV)',
    'fleet': 'a fleet of vehicles from the drives they make: suspension health over time',
    'frf': 'frequency response magnitudes per metre of front-wheel road',
    'graph': 'run the ROS graph as processes: drive, optionally optimise and drive again',
    'identify': 'estimate vehicle parameters (default: suspension stiffness and damping) from drives',
    'modes': 'modal analysis and axle natural frequencies / damping ratios',
    'optimize': 'optimise front/rear suspension stiffness and damping',
    'params': 'the vehicle parameters (SI), as the vehicle node reads its files',
    'report': 'the paper\'s figures and tables from one command (Markdown, HTML, JSON)',
    'response': 'frequency-domain response RMS on an ISO 8608 road',
    'road': 'ISO 8608 roads: generate synthetic profiles, fit measured ones',
    'simulate': 'time-domain ride of the half-car over an ISO 8608 road or a profile file',
    'study': 'a design study: vehicles x roads x speeds x designs on a Dask cluster',
    'validate': 'a recorded drive against the model over the measured (MR) and an ISO (SR) road',
    'view': 'a Foxglove WebSocket server: a bag, or the live ROS graph',
}
