"""A depth frame as a robot's camera gives it, and what can be known from it alone: the frame and
its intrinsics (`frame`), the support plane and the object's pixels (`segment`), the observed
solid and the model's top-down view of it (`observed`), the object estimates verified planning
simulates on, the solid or its symmetric completion (`completion`), and synthetic frames of a mesh on a
table with a sensor's noise (`synthetic`, for studies and tests)."""
