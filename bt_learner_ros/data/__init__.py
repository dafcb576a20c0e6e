"""Data: demonstrations and task descriptions on disk, the feature function, crash-safe files, recording.

Depends only on :mod:`bt_learner_ros.errors`. ``dataset`` (the CSV contract), ``task`` (``task.yaml``),
``features`` (the pair-distance features), ``files`` (atomic writes, fsync), ``recording`` (the
recorder node's core).
"""
