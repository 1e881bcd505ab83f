"""5-DOF half-car with seat: parameters, Lagrange equations, frequency and time domain.

Pure numerical code (numpy/scipy); the ROS 2 node is :mod:`halfcar_model.halfcar_model_node`.
"""
