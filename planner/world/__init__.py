"""Sect. 2 of the paper, the world: the arena and its obstacles (geometry), UAV kinematics
(eq. 1), the sensing model (eq. 2), target motion (eq. 3-5), the ground stations' observations and
Kalman fusion (eq. 3 and the line after it), the collision constraint of Sect. 2.4 (separation),
and the physical world of one run that ties them together."""
