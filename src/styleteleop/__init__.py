"""styleteleop: real-time style-based teleoperation of a physically simulated humanoid.

The method of Chen et al., "Style-Based Teleoperation", Sensors 2022, 22, 1457, as software:
capture -> processing -> motion -> control -> sim, see the README.
"""

__version__ = "0.1.0"
