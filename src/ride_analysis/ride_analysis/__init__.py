"""Rides beyond one model run, as libraries without rclpy.

The half-car validated and identified against measured drives, design studies and fleets of bags on
Dask, and the summaries the CLI verbs and the report print.
"""
