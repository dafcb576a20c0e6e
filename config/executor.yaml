# executor_node parameters (docs/nodes.md). Start with:
#   executor_node --ros-args --params-file config/executor.yaml \
#     -r tree:=/learner/tree -r conditions:=/learner/conditions
# (node name "executor"; the skill server answers ExecuteSkill goals on execute_skill)
executor:
  ros__parameters:
    tick_rate_hz: 20.0          # timer tick rate
    feature_timeout_s: 0.5      # older features are unknown: conditions fail, running skills are cancelled
    stop_on_success: false      # false: keep ticking after SUCCESS so a perturbation is recovered
    tick_on_events: true        # also tick right after a feature frame, tree or skill result (low latency)
    snapshot_period_s: 1.0      # per-node snapshot on every status change and at least this often
    stuck_timeout_s: 5.0        # no action and no SUCCESS for this long: status names the blocking condition
    stuck_restarts: 32          # one action started this many times without SUCCESS: also stuck (0 = off; the evaluation's livelock bound)
