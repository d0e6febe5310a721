# Solver statistics of the sph_fluid node, one per published cloud (topic fluid/stats).
# The Rust twin is sph_fluid::ros::msgs::FluidStats (same field order; tests/msg_twins.rs checks).
std_msgs/Header header
uint64 frame                 # published frame number since start (1, 2, ...); gaps mean loss
float64 sim_time             # simulated time [s]
float64 dt                   # time step of the last step [s]
uint64 steps                 # steps since start or reset
uint32 divergence_iterations # DFSPH divergence-solve iterations in the last step
uint32 density_iterations    # pressure (density) solve iterations in the last step
float32 density_error        # average density error of the last step [%]: the DFSPH solve's predicted one, WCSPH/seed's measured compression
float32 measured_density_error      # measured mean compression max(rho - rho0, 0)/rho0 of the last step's positions [%]
float32 measured_density_error_max  # the largest compression of the same measurement [%]
uint64 cap_hits              # DFSPH solves stopped at dfsph_max_iterations unconverged, since start or reset (healthy: 0)
uint32 particle_count        # active particles
uint32 capacity              # particle capacity (fluid + room for emitters)
uint32 published_points      # points in the cloud published with this frame (after the cap)
float32 step_time_ms         # wall time of the last step [ms]
float32 time_scale           # requested simulated seconds per wall second
float32 realtime_factor      # achieved simulated seconds per wall second over the last frame
bool keeping_up              # false when the solver could not reach time_scale
bool paused                  # true while paused (the pause service)
uint64 emitted               # particles emitted since start or reset
uint64 sunk                  # particles removed by sinks since start or reset
float64 viscosity            # kinematic viscosity in use by the solver [m^2/s]
string solver                # dfsph, wcsph or seed
string backend               # cpu or gpu
