# What the executor is doing: published after every tick.

uint8 STATE_NO_TREE=0
uint8 STATE_RUNNING=1
uint8 STATE_SUCCESS=2
uint8 STATE_FAILURE=3

# stamp: time of the tick.
std_msgs/Header header

# One of the STATE_* constants: the root's status, or NO_TREE before a tree arrived.
uint8 state

# The action whose skill is running, empty when none.
string current_action

# Ticks since the current tree was loaded.
uint64 tick_count

# True when the latest feature frame is older than the executor's feature timeout.
bool features_stale

# Number of tree nodes of the current tree.
uint32 n_nodes

# Per-node status in depth-first order (like py_trees_ros snapshots).
NodeStatus[] nodes

# Text picture of the tree with statuses, for humans.
string snapshot

# True when nodes and snapshot are filled: on every tick where a node's status changed, and at least
# every snapshot_period_s; false on the ticks in between (keeps status cheap for 1000-node trees).
bool has_snapshot

# Why the latest tree received was rejected (the previous tree keeps running); empty when accepted.
string tree_rejected

# Stamp (header stamp of the LearnedTree) of the tree being executed.
builtin_interfaces/Time tree_stamp

# While the tree is stuck (no action running and the root not succeeding for stuck_timeout_s, or
# one action started stuck_restarts times without SUCCESS): the condition that blocks, with its range and
# live value, e.g. "blocked: Drop-Trash pre dz_trash_trashcan in [-0.37, -0.33], is -0.29"; empty
# otherwise.
string blocked
