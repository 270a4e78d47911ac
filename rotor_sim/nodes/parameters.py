"""Reading a node's declared parameters as the types of their defaults."""

from rclpy.node import Node
from rclpy.parameter import Parameter

from rotor_sim.model.config import as_declared


def declared_value(node: Node, name: str, default: object) -> object:
    """Parameter ``name`` of ``node`` as the type of ``default``
    (:func:`~rotor_sim.model.config.as_declared`); a float parameter given an integer
    (``-p max_speedup:=3``) is stored back as the float, so that ``ros2 param get`` shows
    what the node uses. Call it before the node's parameter callbacks are added.

    Raises:
        ConfigError: a float parameter given something other than a number, naming it.
    """
    value = node.get_parameter(name).value
    declared = as_declared(name, value, default)
    if type(declared) is not type(value):
        node.set_parameters([Parameter(name, value=declared)])
    return declared
