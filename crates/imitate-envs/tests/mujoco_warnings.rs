//! MuJoCo's warnings go to stderr, once each, and never into a `MUJOCO_LOG.TXT` in the user's
//! working directory (MuJoCo's default handler writes one there). Its own process: it changes
//! the working directory.
#![cfg(feature = "mujoco")]

#[test]
fn making_environments_writes_no_mujoco_log_into_the_working_directory() {
    let dir = std::env::temp_dir().join(format!("imitate-mujoco-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("mkdir");
    std::env::set_current_dir(&dir).expect("cd");
    for _ in 0..3 {
        // half_cheetah.xml uses `settotalmass`, which MuJoCo 3.17 warns about on every load.
        imitate_envs::make("HalfCheetah-v5").expect("HalfCheetah-v5");
        imitate_envs::make("Humanoid-v5").expect("Humanoid-v5");
    }
    let files: Vec<_> = std::fs::read_dir(&dir)
        .expect("ls")
        .flatten()
        .map(|e| e.file_name())
        .collect();
    let _ = std::fs::remove_dir(&dir);
    assert!(files.is_empty(), "the working directory got {files:?}");
}
