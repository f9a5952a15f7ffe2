"""tf2's exception hierarchy, so that ``except`` clauses read as they do with tf2_ros.

Every error a lookup can raise derives from :class:`TransformException`. The messages follow
tf2's wording (``Lookup would require extrapolation into the future.  Requested time ...``) so
that a search for the text finds the usual explanations.
"""


class TransformException(Exception):
    """Base class of every transform-tree error."""


class LookupException(TransformException):
    """A frame is unknown to the buffer (or the tree contains a loop)."""


class ConnectivityException(TransformException):
    """Both frames exist but belong to different, unconnected trees."""


class ExtrapolationException(TransformException):
    """The requested time lies outside the data held for a link on the path."""


class ForwardExtrapolationException(ExtrapolationException):
    """The requested time is after the newest sample of a link (tf2's code 4)."""


class BackwardExtrapolationException(ExtrapolationException):
    """The requested time is before the oldest sample of a link (tf2's code 5)."""


class NoDataForExtrapolationException(ExtrapolationException):
    """A link holds a single sample at another time, or none at all (tf2's code 6)."""


class InvalidArgumentException(TransformException):
    """An argument is malformed: an empty frame id, a negative or non-integer time."""


class TimeoutException(TransformException):
    """``wait_for_transform`` gave up after its timeout."""


__all__ = [
    'BackwardExtrapolationException', 'ConnectivityException', 'ExtrapolationException',
    'ForwardExtrapolationException', 'InvalidArgumentException', 'LookupException',
    'NoDataForExtrapolationException', 'TimeoutException', 'TransformException',
]
