"""Refused inserts as values: a code from :class:`RejectionCode`, the frame and tf2's text."""

from dataclasses import dataclass
from enum import StrEnum


class RejectionCode(StrEnum):
    """Why :class:`~kin_ros.tree.TransformBuffer` refused a transform (tf2's names).

    Members are strings equal to their tf2-style code (``RejectionCode.OLD_DATA ==
    'TF_OLD_DATA'``), so counts keyed by them compare with plain strings.
    """

    BAD_INPUT = 'TF_BAD_INPUT'  # not a transform, a frame id that is not a string, ...
    SELF_TRANSFORM = 'TF_SELF_TRANSFORM'  # frame_id == child_frame_id
    NO_CHILD_FRAME_ID = 'TF_NO_CHILD_FRAME_ID'
    NO_FRAME_ID = 'TF_NO_FRAME_ID'
    BAD_STAMP = 'TF_BAD_STAMP'  # a negative stamp
    FUTURE_DATA = 'TF_FUTURE_DATA'  # a stamp beyond the buffer's max_future_ns
    NAN_INPUT = 'TF_NAN_INPUT'  # a nan or infinite value
    DENORMALIZED_QUATERNION = 'TF_DENORMALIZED_QUATERNION'  # |‖q‖² − 1| >= 1e-2
    KIND_SWITCH = 'TF_KIND_SWITCH'  # a static frame sent as dynamic or the reverse
    OLD_DATA = 'TF_OLD_DATA'  # older than the cache window behind the frame's newest sample
    CYCLE = 'TF_CYCLE'  # the child is already an ancestor of the parent


@dataclass(frozen=True, slots=True)
class Rejection:
    """One refused insert: ``code``, the child ``frame`` it named and the logged ``text``.

    ``text`` starts with the code (``'TF_OLD_DATA ignoring data from the past ...'``), as the
    message on the ``kin_ros.tree`` logger does.
    """

    code: RejectionCode
    frame: str
    text: str

    def __str__(self) -> str:
        """Return the logged text."""
        return self.text
