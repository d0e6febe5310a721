# A nozzle emitter: a disc that emits layers of particles along its direction.
# Also reachable as parameters emitters.<name>.position, .direction, ... (see the README).
string name                  # unique name: letters, digits and _, not starting with a digit
float64[3] position          # disc centre [m], inside the domain
float64[3] direction         # emission direction (normalised on use; not zero)
float64 radius               # disc radius [m], (0, 10]
float64 speed                # exit speed [m/s], [0, 100]; 0 pauses the nozzle
float64 start                # simulated time at which emission starts [s], >= 0
float64 stop                 # simulated time at which emission stops [s]; negative = never
bool enabled                 # whether the nozzle runs
