//! Gymnasium's MuJoCo environments (v5), on MuJoCo 3.17.0 through the `mujoco-rs` crate.
//!
//! Only built with the cargo feature `mujoco`. MuJoCo itself is the shared library of the PyPI
//! `mujoco==3.17.0` wheel and the model XMLs are those of the PyPI `gymnasium==1.4.0` package:
//! `scripts/setup_mujoco.sh` installs both into `.venv-mujoco` and prints the exports to use
//! (`MUJOCO_DYNAMIC_LINK_DIR` and `LD_LIBRARY_PATH` for building and running,
//! `IMITATE_MUJOCO_ASSETS` for the XMLs).
//!
//! The ports follow `gymnasium/envs/mujoco/mujoco_env.py`, `half_cheetah_v5.py` and
//! `humanoid_v5.py` with their default arguments, operation for operation (a step sets
//! `ctrl`, runs `frame_skip` calls of `mj_step` and, where the observation or reward needs
//! `cfrc_ext`, `mj_rnePostConstraint`). Gymnasium's observations are float64; [`Env::step`]
//! returns their float32 cast and `observation_f64` the exact values. The reset noise is drawn
//! from this crate's ChaCha8 generator rather than numpy's PCG64, so seeds do not give
//! Gymnasium's initial states; parity tests set the recorded state with `set_state`.
//!
//! [`Env::step`]: crate::Env::step

mod half_cheetah;
mod humanoid;

pub use half_cheetah::HalfCheetah;
pub use humanoid::Humanoid;

use crate::{EnvError, Space};
use mujoco_rs::mujoco_c::{mjVERSION_HEADER, mj_version, mjtState};
use mujoco_rs::wrappers::{MjData, MjModel};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What to do when MuJoCo or the model files are missing.
const SETUP_HINT: &str = "run scripts/setup_mujoco.sh and use the exports it prints \
     (MUJOCO_DYNAMIC_LINK_DIR, LD_LIBRARY_PATH, IMITATE_MUJOCO_ASSETS)";

/// The MuJoCo state kept by `save_state`: everything `mj_step` reads (mjSTATE_INTEGRATION).
const STATE_SPEC: mjtState = mjtState::mjSTATE_INTEGRATION;

fn setup_error(msg: impl std::fmt::Display) -> EnvError {
    EnvError::Setup(format!("{msg}; {SETUP_HINT}"))
}

/// MuJoCo's warnings already printed by [`on_warning`].
static WARNED: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// MuJoCo's warning callback: prints each distinct warning once to stderr. MuJoCo's default
/// handler also appends every warning to `MUJOCO_LOG.TXT` in the working directory (one line
/// per environment made: Gymnasium's half_cheetah.xml uses the deprecated `settotalmass`);
/// the Python bindings replace it too.
unsafe extern "C" fn on_warning(msg: *const std::ffi::c_char) {
    if msg.is_null() {
        return;
    }
    // SAFETY: MuJoCo passes a NUL-terminated message that lives for the call.
    let text = unsafe { std::ffi::CStr::from_ptr(msg) }
        .to_string_lossy()
        .into_owned();
    if let Ok(mut seen) = WARNED.lock() {
        if !seen.contains(&text) {
            eprintln!("MuJoCo warning: {text}");
            seen.push(text);
        }
    }
}

/// Installs [`on_warning`] as MuJoCo's warning handler (once per process).
fn install_warning_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: written once, before any model is compiled by this crate; MuJoCo reads it
        // when it warns.
        unsafe { mujoco_rs::mujoco_c::mju_user_warning = Some(on_warning) };
    });
}

/// Checks that the MuJoCo library loaded at run time is the 3.17.0 that `mujoco-rs` was
/// generated against (it would panic otherwise).
pub fn check_mujoco_version() -> Result<(), EnvError> {
    // SAFETY: mj_version is a pure query of the loaded library.
    let linked = unsafe { mj_version() };
    if linked as u32 != mjVERSION_HEADER {
        return Err(setup_error(format!(
            "the MuJoCo library loaded at run time has version {linked}, mujoco-rs needs \
             {mjVERSION_HEADER} (MuJoCo 3.17.0)"
        )));
    }
    Ok(())
}

/// The directory holding Gymnasium's MuJoCo model XMLs: `$IMITATE_MUJOCO_ASSETS` (if set and not
/// empty), else the
/// one inside this workspace's `.venv-mujoco` (as made by `scripts/setup_mujoco.sh`).
pub fn assets_dir() -> Result<PathBuf, EnvError> {
    if let Some(dir) = std::env::var_os("IMITATE_MUJOCO_ASSETS").filter(|d| !d.is_empty()) {
        let dir = PathBuf::from(dir);
        if dir.is_dir() {
            return Ok(dir);
        }
        return Err(setup_error(format!(
            "IMITATE_MUJOCO_ASSETS={} is not a directory",
            dir.display()
        )));
    }
    let lib = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv-mujoco/lib");
    if let Ok(entries) = std::fs::read_dir(&lib) {
        for entry in entries.flatten() {
            let dir = entry
                .path()
                .join("site-packages/gymnasium/envs/mujoco/assets");
            if dir.is_dir() {
                return Ok(dir);
            }
        }
    }
    Err(setup_error(
        "IMITATE_MUJOCO_ASSETS is not set and .venv-mujoco holds no gymnasium assets",
    ))
}

/// A loaded model and its data, as `MujocoEnv` holds them.
pub(crate) struct Sim {
    data: MjData<Arc<MjModel>>,
    init_qpos: Vec<f64>,
    init_qvel: Vec<f64>,
    frame_skip: usize,
    action_space: Space,
}

impl Sim {
    /// `MujocoEnv.__init__`: loads `xml` from [`assets_dir`].
    fn load(xml: &str, frame_skip: usize) -> Result<Self, EnvError> {
        check_mujoco_version()?;
        install_warning_handler();
        let path = assets_dir()?.join(xml);
        if !path.is_file() {
            return Err(setup_error(format!("{} not found", path.display())));
        }
        let model = MjModel::from_xml(&path)
            .map_err(|e| setup_error(format!("MuJoCo cannot load {}: {e}", path.display())))?;
        let model = Arc::new(model);
        let data = MjData::try_new(model.clone())
            .map_err(|e| EnvError::Setup(format!("MuJoCo cannot allocate data: {e}")))?;
        let init_qpos = data.qpos().to_vec();
        let init_qvel = data.qvel().to_vec();
        // `_set_action_space`: the float32 cast of actuator_ctrlrange.
        let (low, high) = model
            .actuator_ctrlrange()
            .iter()
            .map(|r| (r[0] as f32, r[1] as f32))
            .unzip();
        Ok(Self {
            data,
            init_qpos,
            init_qvel,
            frame_skip,
            action_space: Space::Box { low, high },
        })
    }

    fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// `self.dt`: `model.opt.timestep * frame_skip`.
    fn dt(&self) -> f64 {
        self.model().opt().timestep * self.frame_skip as f64
    }

    /// `mj_resetData` followed by `set_state(qpos, qvel)` (which ends with `mj_forward`), as
    /// `MujocoEnv.reset` then `reset_model` do.
    fn reset_to(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        if qpos.len() != self.init_qpos.len() || qvel.len() != self.init_qvel.len() {
            return Err(EnvError::BadState(format!(
                "qpos/qvel have {}/{} values, the model has nq={}, nv={}",
                qpos.len(),
                qvel.len(),
                self.init_qpos.len(),
                self.init_qvel.len()
            )));
        }
        self.data.reset();
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
        Ok(())
    }

    /// `_step_mujoco_simulation`: ctrl = action, `frame_skip` x `mj_step`, and
    /// `mj_rnePostConstraint` when `rne_post` (it computes `cfrc_ext`).
    fn simulate(&mut self, action: &[f32], rne_post: bool) {
        for (c, &a) in self.data.ctrl_mut().iter_mut().zip(action) {
            *c = f64::from(a);
        }
        for _ in 0..self.frame_skip {
            self.data.step();
        }
        if rne_post {
            self.data.rne_post_constraint();
        }
    }

    fn save(&self) -> SavedSim {
        SavedSim {
            state: self.data.state(STATE_SPEC as u32).into_vec(),
        }
    }

    /// Restores a [`SavedSim`], then recomputes the derived quantities (`mj_forward`, and
    /// `mj_rnePostConstraint` when `rne_post`).
    fn restore(&mut self, saved: &SavedSim, rne_post: bool) -> Result<(), EnvError> {
        let expected = self.model().state_size(STATE_SPEC as u32);
        if saved.state.len() != expected {
            return Err(EnvError::BadState(format!(
                "MuJoCo state has {} values, this model's has {expected}",
                saved.state.len()
            )));
        }
        self.data.reset();
        self.data
            .set_state(&saved.state, STATE_SPEC as u32)
            .map_err(|e| EnvError::BadState(format!("MuJoCo: {e}")))?;
        self.data.forward();
        if rne_post {
            self.data.rne_post_constraint();
        }
        Ok(())
    }
}

/// The MuJoCo part of a saved state: `mj_getState(mjSTATE_INTEGRATION)` (time, qpos, qvel,
/// act, qacc_warmstart, ctrl, applied forces, ...), so that stepping on is exact.
#[derive(Serialize, Deserialize)]
pub(crate) struct SavedSim {
    state: Vec<f64>,
}

/// The saved state of a MuJoCo environment.
#[derive(Serialize, Deserialize)]
pub(crate) struct Saved<Extra> {
    id: String,
    sim: SavedSim,
    rng: ChaCha8Rng,
    reset: bool,
    extra: Extra,
}

/// `np_random.uniform(low, high, size=n)`: `low + (high - low) * U[0, 1)`.
fn uniform(rng: &mut ChaCha8Rng, low: f64, high: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| low + (high - low) * rng.random::<f64>())
        .collect()
}

/// `np_random.standard_normal(n)`.
fn standard_normal(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal))
        .collect()
}

/// `np.sum` of a contiguous float64 array: numpy's pairwise summation (blocks of 128, eight
/// accumulators), bit for bit.
fn np_sum_f64(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0f64; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for j in 0..8 {
                r[j] += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        np_sum_f64(&a[..n2]) + np_sum_f64(&a[n2..])
    }
}

fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn unbounded(n: usize) -> Space {
    Space::Box {
        low: vec![f32::NEG_INFINITY; n],
        high: vec![f32::INFINITY; n],
    }
}

#[cfg(test)]
mod tests {
    use super::np_sum_f64;

    #[test]
    fn pairwise_sum_matches_plain_sum_closely() {
        let a: Vec<f64> = (0..300).map(|i| (i as f64 * 0.37).sin()).collect();
        for n in [0, 1, 7, 8, 9, 17, 84, 128, 129, 300] {
            let plain: f64 = a[..n].iter().sum();
            assert!((np_sum_f64(&a[..n]) - plain).abs() < 1e-12);
        }
    }
}
