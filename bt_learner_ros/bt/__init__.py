"""Behavior Trees: the tree model and its BehaviorTree.CPP v4 XML, the py_trees behaviours, the executor.

``tree`` (the model, XML, validation, a text picture), ``behaviours`` (the model as a py_trees tree
that can be ticked), ``engines`` (a tree loaded in an engine as a ticker: ``py_trees_engine``,
``btcpp_engine`` -- BehaviorTree.CPP, imported lazily), ``executor`` (ticking it reactively against live
features: the executor node's core), ``pictures`` (a PNG or ``.dot`` of a tree; opt-in). Depends only on
:mod:`bt_learner_ros.errors` (and py_trees; behaviortreepy for the BehaviorTree.CPP engine).
"""
