//! Integration tests of the LeRobot reader.

mod real_data;
