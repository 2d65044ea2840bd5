//! Readers and writers for the formats that users bring.

pub mod generic;
pub mod kfgins;
pub mod npy;
pub mod rtklib;
pub mod smartpnt;
pub mod table;
pub mod wid;
pub mod xsens;

pub use generic::{
    AccelUnit, AngleUnit, Column, ColumnMap, HeaderMode, TextImuOptions, TextImuSpec, TimeInput,
    read_text_imu, read_text_imu_full, write_text_imu, write_text_imu_with,
};
pub use kfgins::{
    read_kfgins_gnss, read_kfgins_imu, read_kfgins_truth, write_kfgins_gnss, write_kfgins_imu,
    write_kfgins_truth,
};
pub use npy::{npy_bytes, read_npy, write_npy};
pub use rtklib::read_rtklib_pos;
pub use smartpnt::{
    ImrHeader, SmartPntRover, read_ie_truth, read_imr, read_smartpnt_readme, write_ie_truth, write_imr,
    write_smartpnt_readme,
};
pub use table::{TextTableSpec, read_text_gnss, read_text_truth};
pub use wid::{WID_MRU_RATE_HZ, read_wid_mru, read_wid_mru_gnss};
pub use xsens::read_xsens_dot;
