"""Learning: the paper's method, from aligned demonstrations to a Behavior Tree.

In the order of the method: ``config`` (how to learn: selectors, thresholds, defaults), ``preprocessing``
(jittering, interpolation, segmentation, per-action scaling), ``preselection`` (F-hat: decision tree or
correlation clustering), ``criteria`` (eqs. 2-8: VAD, VWD, SSD), ``kmeans`` (1-D K-means for SSD),
``selection`` (the selectors), ``ranges`` (eq. 1), ``action_models`` (what backchaining knows of each action),
``goal`` (the goal, from the end states), ``backchain`` (the tree), ``pipeline``
(:func:`~bt_learner_ros.learning.pipeline.learn` and its outputs), ``from_folder`` (learning from a recorder's
folder). Beside the method: ``relevance`` (the ``task`` pre-selection), ``edits`` (corrections of learned
conditions), ``learned_files`` (a learned folder's ``conditions.json`` and ``report.json``), ``corrections``
(rebuilding the tree from edited conditions), ``plots`` (pictures, matplotlib, opt-in).

Depends on :mod:`bt_learner_ros.data` and the tree model :mod:`bt_learner_ros.bt.tree`.
"""
