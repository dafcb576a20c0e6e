"""bt_learner_ros: learn reactive Behavior Trees from human demonstrations.

The sub-packages, each depending only on those listed before it::

    errors        the one error hierarchy
    data          demonstrations, task.yaml, features, crash-safe files, recording
    bt            the tree model + BehaviorTree.CPP XML, py_trees behaviours, the executor
    learning      the paper's method: pre-selection, condition selection, ranges, backchaining
    perception    ArUco markers -> distance features (data)
    simulation    simulated demonstrations and a world that runs trees (data, bt)
    evaluation    metrics, methods, runs, tables (learning, simulation; perception: through the camera)
    commands, cli the bt-learn command (everything above)
    nodes, demo   the ROS 2 nodes and the ``make demo`` orchestrator: the only modules that import rclpy

Everything but ``bt_learner_ros.nodes`` and ``bt_learner_ros.demo`` is the ROS-free core: it never
imports rclpy or the generated ``bt_learner_msgs`` messages, so the method can be used as a plain
library (and is tested without any middleware).
"""

__version__ = "0.1.0"
