//! Missing MuJoCo model files give an error that says how to set MuJoCo up (not a panic).
//! A test binary of its own, because it changes the process environment.
#![cfg(feature = "mujoco")]

use imitate_envs::{make, EnvError};

#[test]
fn missing_assets_say_to_run_the_setup_script() {
    let empty = std::env::temp_dir().join(format!("imitate-no-assets-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    for dir in [empty.clone(), empty.join("does-not-exist")] {
        std::env::set_var("IMITATE_MUJOCO_ASSETS", &dir);
        for id in ["HalfCheetah-v5", "Humanoid-v5"] {
            let err = make(id).err().expect("no model files there");
            assert!(matches!(err, EnvError::Setup(_)), "{err}");
            assert!(err.to_string().contains("scripts/setup_mujoco.sh"), "{err}");
        }
    }
    std::fs::remove_dir_all(&empty).unwrap();
}
