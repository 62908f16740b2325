//! With the `mujoco` feature, gives the `imitate` binary an rpath to `$MUJOCO_DYNAMIC_LINK_DIR`
//! so that it finds libmujoco.so at run time (see scripts/setup_mujoco.sh). Does nothing
//! without the feature.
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
