"""The errors of ROS 2 interfaces: a type that is not installed, a definition, a value."""

__all__ = ['InterfaceError', 'UnknownTypeError', 'DefinitionError', 'MessageValueError']


class InterfaceError(ValueError):
    """A message type or message value problem, with a one-line message for the user."""


class UnknownTypeError(InterfaceError):
    """A message type that is not installed (or not a valid ``pkg/msg/Type`` name)."""


class DefinitionError(InterfaceError):
    """The ``.msg`` definition or type description of a type cannot be found or assembled."""


class MessageValueError(InterfaceError):
    """YAML that does not fit the message type; ``field`` is the dotted path of the culprit."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"field '{field}': {problem}" if field else problem)
        self.field = field
        self.problem = problem
