"""The graph's drives without ROS, as independent references for the graph tests: the road
node's road synthesised directly, simulated and evaluated in batch."""

import numpy as np

from comfort_eval.evaluator import evaluate
from halfcar_model.simulate import simulate
from road_profile.iso8608 import RoadSpectrum
from road_profile.synthesis import RoadStream


def offline_drive(vehicle, road_class: str, seed: int, speed_kmh: float, fs: float, length_m: float):
    """(ride, evaluation dict) of the drive the road node makes of these settings."""
    speed = speed_kmh / 3.6
    n = int(np.floor(length_m / (speed / fs) + 1e-9)) + 1
    q = RoadStream(RoadSpectrum.from_class(road_class), speed / fs, seed=seed).next(n)
    ride = simulate(vehicle, q, fs, speed)
    return ride, evaluate(ride.outputs['seat_accel'], fs).as_dict()
