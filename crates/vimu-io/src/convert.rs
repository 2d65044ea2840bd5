//! Reading and writing any supported IMU format by name.
