# nad.Detection: the largest region of one colour in a camera frame.
string color                 # red, green, blue, lightgreen, ...
string kind                  # "object" (a brick colour) or "ground" (a patch colour)
bool visible                 # a region of that colour is in the frame
float64 angle                # rad, horizontal angle of its centroid, counter-clockwise (left) positive
float64 distance             # m, floor distance from the robot's centre to its lower edge (0: not visible)
float64 area                 # region area as a fraction of the image
int32 bottom_row             # image row of its lower bound, px (-1: not visible)
bool at_bottom               # it touches the image's bottom edge: distance is an upper bound
bool ahead                   # (grounds) it covers the floor strip straight ahead of the gripper
string role                  # "target", "ground" or "none"
bool held                    # (bricks) not in this frame: vision's selection field holds its last values
bool under                   # (grounds) it flanks the target brick at the image bottom on both sides
