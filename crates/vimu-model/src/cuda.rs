//! Loads libtorch's CUDA backend at run time.
//!
//! A program linked with the default `--as-needed` keeps no reference to `libtorch_cuda.so`
//! (nothing calls into it by name), so libtorch sees no GPU even where one is. Opening the
//! library beside the `libtorch_cpu.so` the program runs with, before anything asks libtorch
//! about CUDA, runs its static registrations (the CUDA kernels, the CUDA hooks) exactly as a
//! link-time dependency would. This is what lets one small binary, built on a CPU machine,
//! use the GPU of a node whose PyTorch provides the libraries (see README, "On a GPU machine").

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::PathBuf;
use std::sync::OnceLock;

unsafe extern "C" {
    fn dlopen(filename: *const c_char, flag: c_int) -> *mut c_void;
    fn dlerror() -> *mut c_char;
}
const RTLD_NOW: c_int = 2;
const RTLD_GLOBAL: c_int = 0x100;

/// The folder of the `libtorch_cpu.so` mapped into this process, read from `/proc/self/maps`
/// (libtorch is loaded once the first tensor exists; this forces that).
pub fn libtorch_dir() -> Option<PathBuf> {
    let _ = tch::Tensor::zeros([1], (tch::Kind::Float, tch::Device::Cpu));
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    maps.lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .find(|p| p.ends_with("/libtorch_cpu.so"))
        .and_then(|p| PathBuf::from(p).parent().map(PathBuf::from))
}

/// The libtorch release beside the loaded library (`torch/version.py` of a wheel), if known.
pub fn libtorch_version() -> Option<String> {
    let dir = libtorch_dir()?;
    let text = std::fs::read_to_string(dir.parent()?.join("version.py")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("__version__ = "))
        .map(|v| v.trim().trim_matches(['\'', '"']).to_string())
}

/// Opens `libtorch_cuda.so` from the folder of the loaded libtorch, once per process.
/// `Err` says why CUDA cannot be used (no such library: a CPU-only libtorch; or the loader's
/// message, typically a missing cuDNN or cuBLAS).
pub fn load() -> Result<(), String> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED.get_or_init(open).clone()
}

fn open() -> Result<(), String> {
    let dir = libtorch_dir().ok_or("libtorch_cpu.so is not mapped into this process")?;
    let lib = dir.join("libtorch_cuda.so");
    if !lib.exists() {
        return Err(format!("{} does not exist (a CPU-only libtorch)", lib.display()));
    }
    let c = CString::new(lib.to_string_lossy().as_bytes()).map_err(|e| e.to_string())?;
    // SAFETY: dlopen with a valid NUL-terminated path; the handle is kept open for the life
    // of the process on purpose (its registrations must stay). dlerror returns a
    // NUL-terminated string owned by the loader or null.
    let handle = unsafe { dlopen(c.as_ptr(), RTLD_NOW | RTLD_GLOBAL) };
    if handle.is_null() {
        let msg = unsafe {
            let e = dlerror();
            if e.is_null() {
                "unknown loader error".to_string()
            } else {
                CStr::from_ptr(e).to_string_lossy().into_owned()
            }
        };
        return Err(format!("cannot load {}: {msg}", lib.display()));
    }
    Ok(())
}
