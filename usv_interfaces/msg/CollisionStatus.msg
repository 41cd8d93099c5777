# Plant's collision check of the hull circle against /map (published on /usv/collision).
std_msgs/Header header
bool in_collision       # the hull circle overlaps an occupied cell now
float64 clearance       # m, distance from the hull circle to the nearest occupied cell (negative = overlap)
uint32 collision_count  # number of separate collision events since the start
