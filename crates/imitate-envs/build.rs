//! With the `mujoco` feature, gives this crate's own tests and examples an rpath to
//! `$MUJOCO_DYNAMIC_LINK_DIR`, so they find libmujoco.so without LD_LIBRARY_PATH. (Cargo does
//! not pass link arguments on to other crates' binaries: those need LD_LIBRARY_PATH or an rpath
//! of their own; see scripts/setup_mujoco.sh.) Does nothing without the feature.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let mujoco = std::env::var_os("CARGO_FEATURE_MUJOCO").is_some();
    let linux = std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux");
    if mujoco && linux {
        if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
}
