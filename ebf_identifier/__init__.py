"""ebf_identifier: online identification of nonlinear dynamics on a ROS 2 graph."""

__version__ = '0.1.0'
