//! Shared by the build scripts of every package whose binaries (programs, tests, benches)
//! load a native library from `.deps/`: libtorch, MuJoCo or the embedded CPython that hosts
//! GTSAM. Cargo passes a build script's link arguments only to that package's own targets,
//! so each such package calls [`link`] from its `build.rs`.

use std::path::{Path, PathBuf};

/// A native library installed by `scripts/setup.sh`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Native {
    /// libtorch_cpu and libc10 (tch).
    Torch,
    /// libmujoco (mujoco-rs).
    Mujoco,
    /// libpython3.11 and the Python packages (gtsam, numpy) it imports.
    Python,
}

const FIX: &str = "run `make setup` (or `bash scripts/setup.sh`) in the repository root";

/// The `.deps` folder, from `VIMU_DEPS_DIR` (set in `.cargo/config.toml`).
pub fn deps_dir() -> Result<PathBuf, String> {
    let dir = std::env::var("VIMU_DEPS_DIR").map_err(|_| {
        format!(
            "VIMU_DEPS_DIR is not set: build from the vimu checkout, whose .cargo/config.toml sets it ({FIX})"
        )
    })?;
    Ok(PathBuf::from(dir))
}

/// Folders that must be on the run-time search path for `which`.
pub fn library_dirs(deps: &Path, which: Native) -> Result<Vec<PathBuf>, String> {
    let need = |p: PathBuf, what: &str| {
        if p.exists() {
            Ok(p)
        } else {
            Err(format!("{what} not found at {}: {FIX}", p.display()))
        }
    };
    match which {
        Native::Torch => Ok(vec![
            need(deps.join("py/torch/lib/libtorch_cpu.so"), "libtorch")?
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default(),
        ]),
        // Linking finds libmujoco.so in the link folder; the loader looks for its SONAME
        // (libmujoco.so.<version>), the file that link points to, in the wheel's own folder.
        Native::Mujoco => {
            let link = need(deps.join("mujoco-link/libmujoco.so"), "libmujoco")?;
            let real =
                std::fs::canonicalize(&link).map_err(|e| format!("{}: {e} ({FIX})", link.display()))?;
            Ok(vec![
                need(deps.join("mujoco-link"), "MuJoCo link folder")?,
                real.parent().map(Path::to_path_buf).unwrap_or_default(),
            ])
        }
        Native::Python => {
            let file = need(deps.join("python-libdir"), "the Python library-folder record")?;
            let dir = std::fs::read_to_string(&file)
                .map_err(|e| format!("cannot read {}: {e} ({FIX})", file.display()))?;
            Ok(vec![need(PathBuf::from(dir.trim()), "libpython's folder")?])
        }
    }
}

/// Emits the rpath link arguments for `natives`, and `VIMU_PY_SITE` (the absolute folder the
/// embedded interpreter must import gtsam and numpy from) when Python is among them.
/// Panics with a message naming the fix when the install is missing, which is how a build
/// script reports an error.
pub fn link(natives: &[Native]) {
    println!("cargo:rerun-if-env-changed=VIMU_DEPS_DIR");
    let result = (|| -> Result<(), String> {
        let deps = deps_dir()?;
        println!("cargo:rerun-if-changed={}", deps.join(".stamp").display());
        for &n in natives {
            for dir in library_dirs(&deps, n)? {
                println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
            }
            if n == Native::Python {
                println!("cargo:rustc-env=VIMU_PY_SITE={}", deps.join("py").display());
            }
        }
        Ok(())
    })();
    if let Err(e) = result {
        panic!("vimu: native dependencies missing: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_install_names_the_fix() {
        let empty = std::env::temp_dir().join(format!("vimu-build-empty-{}", std::process::id()));
        std::fs::create_dir_all(&empty).unwrap();
        for n in [Native::Torch, Native::Mujoco, Native::Python] {
            let err = library_dirs(&empty, n).unwrap_err();
            assert!(err.contains("make setup"), "{err}");
        }
        std::fs::remove_dir_all(&empty).unwrap();
    }

    #[test]
    fn installed_tree_resolves_to_existing_folders() {
        let root = std::env::temp_dir().join(format!("vimu-build-full-{}", std::process::id()));
        let lib = root.join("py/torch/lib");
        std::fs::create_dir_all(&lib).unwrap();
        std::fs::write(lib.join("libtorch_cpu.so"), b"").unwrap();
        std::fs::create_dir_all(root.join("mujoco-link")).unwrap();
        std::fs::create_dir_all(root.join("py/mujoco")).unwrap();
        std::fs::write(root.join("py/mujoco/libmujoco.so.9.9.9"), b"").unwrap();
        std::os::unix::fs::symlink(
            root.join("py/mujoco/libmujoco.so.9.9.9"),
            root.join("mujoco-link/libmujoco.so"),
        )
        .unwrap();
        std::fs::write(root.join("python-libdir"), format!("{}\n", lib.display())).unwrap();
        assert_eq!(library_dirs(&root, Native::Torch).unwrap(), vec![lib.clone()]);
        assert_eq!(
            library_dirs(&root, Native::Mujoco).unwrap(),
            vec![
                root.join("mujoco-link"),
                std::fs::canonicalize(root.join("py/mujoco")).unwrap()
            ]
        );
        assert_eq!(library_dirs(&root, Native::Python).unwrap(), vec![lib]);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
