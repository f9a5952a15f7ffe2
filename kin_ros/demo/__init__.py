"""The pieces of ``make demo`` (the ``demo`` executable, ``kin_ros.nodes.demo``).

- ``settings``: the ``demo:`` section of ``config/demo.yaml`` as a frozen ``DemoSettings``.
- ``children``: start the other executables in their own process groups, end them in order.
- ``question``: where a point fixed in one frame is in another, asked live of a ``Buffer``.
- ``report``: the summary, the frame tree as text and the pictures, from the recording.
"""
