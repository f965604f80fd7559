# tpi_msgs/msg/DemoInfo
# Which demonstration (or task scene) a log holds. Published once, at the start of the log,
# on /tpi/demo_info; this is how the labels travel inside every log format.

std_msgs/Header header

# "demonstration" (a recorded arm motion, the source of a template) or "task" (a new scene)
string kind

# Labels of the demonstration (tpi_logs.template.Labels); 0 when unknown
uint32 experiment
uint32 subject
uint32 trial

# Seed of the generator that produced the log (synthetic sample world); 0 for real recordings
uint64 seed

# Free-form name of the scene
string scene

# What wrote the log, e.g. "tpi-logs 0.1.0 sample"
string generator
