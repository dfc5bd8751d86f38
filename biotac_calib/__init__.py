"""biotac-calib: calibrate SynTouch BioTac tactile sensors from ROS recordings.

Importing the package is cheap on purpose: heavy modules (numpy, rosbags, matplotlib) are
imported by the submodules that need them, so the command line starts instantly.
"""

__version__ = "0.1.0"
