"""Road profiles: ISO 8608 classes and spectra, synthetic and measured roads, wheel inputs.

Pure numerical code (numpy/scipy); the ROS 2 node is :mod:`road_profile.road_profile_node`.
"""
