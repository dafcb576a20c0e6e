"""Evaluation of the paper's section 3: metrics, the compared methods, running them, the tables.

``metrics`` (N_cs, N_sbb, N_nbt), ``methods`` (the table columns and thresholds), ``runner`` (learn,
score and execute per participant, in worker processes; threshold sweeps), ``tables`` (text, Markdown,
JSON). Depends on :mod:`bt_learner_ros.learning`, :mod:`bt_learner_ros.data` and
:mod:`bt_learner_ros.simulation` (execution in the simulated world).
"""
