"""rosbag recording (ROS 1, ROS 2 mcap or sqlite3) and the analysis of any bag.

``record`` (:class:`~planner.bag.record.BagRecorder`, ``record_run``) with ``writer`` (the
topics, bag time and messages) and ``staging`` (storage choice, overwrite checks, staging
folders); ``analysis`` (``analyze_bag``, the text report) with ``reader`` (opening and
reading a bag) and ``frames`` (frames and transforms); ``plot`` (the trajectory PNG). The
command line is :mod:`planner.cli.bag`; :class:`planner.errors.BagError` is their one error.

Layer 6: imports ``sim`` and below.
"""
