# tpi_msgs/msg/PlanInfo
# How a plan was made and how good it is: written once by `tpi-logs plan` on /tpi/plan/info.

std_msgs/Header header

# Id of the template in the store and what wrote the plan, e.g. "tpi-logs 0.1.0"
string template_id
string generator

# "image" (planned per camera in pixels) or "world" (planned in 3-D, metres)
string space

# Parameters: warp regularisation lambda, cloud radius, cloud grid size, route method
float64 lam
float64 radius
uint32 grid
string route

# What the control point pairs rest on: "features" (verified feature matches), "relaxed"
# (a looser ratio test, still RANSAC-verified), "layout" (each steering role's median feature paired)
# or "start" (the resting arm alone); the confidence of such a plan in [0, 1]
string evidence
float64 confidence

# Number of nearest features used, Iterative Plan Adjustment iterations, whether IPA converged
uint32 k
uint32 ipa_iterations
bool converged

# Human-readable warnings (e.g. "waypoint 0 missed by 4.2 px")
string[] warnings

# Metrics, metric_values[i] is the value of metric_names[i] (e.g. apd_px, msd_px2, r2)
string[] metric_names
float64[] metric_values

# Every parameter of the run as a JSON object (the complete, extensible record)
string parameters_json
