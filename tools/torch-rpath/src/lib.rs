//! Build-script helper for the packages that link tch (the trainer and the
//! `actaim` binary): an rpath to libtorch, so that their binaries and tests
//! run without `LD_LIBRARY_PATH`.
//!
//! A library's `cargo:rustc-link-arg` covers only its own package's
//! binaries and tests, and torch-sys's `DEP_TCH_LIBTORCH_LIB` reaches only
//! its direct dependents, so each such package depends on torch-sys and
//! calls [`emit`] from its `build.rs`.

use std::path::Path;
use std::process::Command;

/// Prints the cargo directives. `repo_root` is the workspace root (where
/// `scripts/torch-env` lives).
///
/// # Panics
/// If torch-sys gave no library folder or PyTorch cannot be fetched: a
/// build script reports failure by panicking.
#[allow(clippy::unwrap_used, clippy::panic)]
pub fn emit(repo_root: &Path) {
    // torch-sys (links = "tch") hands its libtorch lib dir to direct dependents.
    let lib = std::env::var("DEP_TCH_LIBTORCH_LIB")
        .unwrap_or_else(|_| panic!("torch-sys must be a direct dependency (DEP_TCH_LIBTORCH_LIB)"));
    if !Path::new(&lib).join("libtorch_cpu.so").exists() {
        // The PyTorch cache was deleted after torch-sys was built: fetch it again.
        let script = repo_root.join("scripts/torch-env");
        let ok = Command::new(&script).status().is_ok_and(|s| s.success());
        assert!(ok, "{} failed", script.display());
    }
    let lib = std::fs::canonicalize(&lib).unwrap_or_else(|e| panic!("libtorch lib dir {lib}: {e}"));
    println!(
        "cargo:rerun-if-changed={}",
        lib.join("libtorch_cpu.so").display()
    );
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    // rustc links with --as-needed, which would drop libtorch_cuda.so (no
    // symbol of it is used directly) and with it CUDA support: keep it.
    if lib.join("libtorch_cuda.so").exists() {
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed,-ltorch_cuda,--as-needed");
    }
}
