//! Physics of articulated objects and a floating gripper.
