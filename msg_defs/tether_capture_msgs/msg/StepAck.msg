# Lockstep handshake: a participant other than the controller has processed a step.
std_msgs/Header header
uint64 step                    # the TetherState step processed
string participant             # the node's name
