"""Suspension optimisation of the half-car: vectorised sweep, refinement, quarter-car route.

Pure numerical code; the ROS 2 service node is :mod:`suspension_optimizer.suspension_optimizer_node`.
"""
