"""ROS-free EDA core: SO(3) helpers, validation, robot model, impedance, control law.

Submodules are imported explicitly (``from eda_ros.core.impedance import CartesianImpedance``) so that
importing one of them does not pull in Pinocchio when it is not needed.
"""
