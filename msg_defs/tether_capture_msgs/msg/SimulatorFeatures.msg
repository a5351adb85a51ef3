# Mirrored from ros-simulation/simulation_interfaces (Apache-2.0, https://github.com/ros-simulation/simulation_interfaces),
# the ROS simulation community's standard simulator-control interfaces (Gazebo implements them).
# Same name and fields, so that a client written against simulation_interfaces only changes the
# package name; that package is not on the registries this project installs from.
# Comments are ours and say what tether_dynamics does (ros/sim_control/, docs/interfaces.md).

# Feature codes (the values of simulation_interfaces; tether_dynamics lists those it supports).
uint8 SPAWNING                  = 0
uint8 DELETING                  = 1
uint8 NAMED_POSES               = 2
uint8 POSE_BOUNDS               = 3
uint8 ENTITY_TAGS               = 4
uint8 ENTITY_BOUNDS             = 5
uint8 ENTITY_BOUNDS_BOX         = 6
uint8 ENTITY_BOUNDS_CONVEX      = 7
uint8 ENTITY_CATEGORIES         = 8
uint8 SPAWNING_RESOURCE_STRING  = 9

uint8 ENTITY_STATE_GETTING      = 10
uint8 ENTITY_STATE_SETTING      = 11
uint8 ENTITY_INFO_GETTING       = 12
uint8 ENTITY_INFO_SETTING       = 13
uint8 SPAWNABLES                = 14

uint8 SIMULATION_RESET          = 20      # ResetSimulation
uint8 SIMULATION_RESET_TIME     = 21      # its SCOPE_TIME
uint8 SIMULATION_RESET_STATE    = 22      # its SCOPE_STATE
uint8 SIMULATION_RESET_SPAWNED  = 23      # its SCOPE_SPAWNED
uint8 SIMULATION_STATE_GETTING  = 24      # GetSimulationState
uint8 SIMULATION_STATE_SETTING  = 25      # SetSimulationState
uint8 SIMULATION_STATE_PAUSE    = 26      # SetSimulationState to STATE_PAUSED

uint8 STEP_SIMULATION_SINGLE    = 31      # StepSimulation with steps = 1
uint8 STEP_SIMULATION_MULTIPLE  = 32      # StepSimulation with steps > 1 (or SimulateSteps)
uint8 STEP_SIMULATION_ACTION    = 33      # the SimulateSteps action

uint8 WORLD_LOADING             = 40      # LoadWorld
uint8 WORLD_RESOURCE_STRING     = 41      # LoadWorld's world_resource.resource_string
uint8 WORLD_TAGS                = 42
uint8 WORLD_UNLOADING           = 43
uint8 WORLD_INFO_GETTING        = 44
uint8 AVAILABLE_WORLDS          = 45

uint16[] features                         # the supported codes above
string[] spawn_formats                    # formats a simulator can spawn from (none here)
string custom_info                        # free text: what this simulator is, where its docs are
