"""The user's own robot: any MJCF with a differential-drive or skid-steer base (``docs/robots.md``).

* :mod:`~patrolnav_mj.robots.model_file`: reading the robot's MJCF (its assets checked);
* :mod:`~patrolnav_mj.robots.inference`: what the model says of the drive (wheels, sides,
  heading, radius, track, footprint, wheel-speed limit, actuator kind);
* :mod:`~patrolnav_mj.robots.attach`: the robot attached into a scenario's scene;
* :mod:`~patrolnav_mj.robots.config`: the inferred sizes in a :class:`RobotConfig`;
* :mod:`~patrolnav_mj.robots.report`: ``patrolnav robot``'s lines, with the calibration.
"""
