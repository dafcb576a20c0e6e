# What the recorder holds: published latched on start-up and after every change.

# stamp: time of the change.
std_msgs/Header header

# True while a demonstration is being recorded.
bool recording

# Participant and demonstration being recorded (empty when not recording).
string participant
string demonstration

# Samples recorded so far in the current demonstration.
uint32 n_samples

# The latest action label received (what the next frames are recorded with; empty = none).
string action_label

# Folder the demonstrations are written to.
string output_dir

# Finished demonstrations on disk, as participant/demonstration.
string[] demonstrations

# Demonstrations found interrupted at start-up (killed or crashed while recording), as
# participant/demonstration: never presented as finished; their partial files were moved to
# <output_dir>/.recording/interrupted/ for inspection.
string[] interrupted

# The latest event, for humans (e.g. "wrote alice/demo_003: 812 samples").
string message
