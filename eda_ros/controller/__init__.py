"""The EDA controller (ROS-free): the Norton network at run time, composing the virtual trajectory of
:mod:`eda_ros.primitives` with the impedance and the law of :mod:`eda_ros.core`
(``eda_controller.EdaController``), and its one parameter declaration (``config.ControllerConfig``).

Submodules are imported explicitly, like the core's.
"""
