//! Expert demonstrations in `.npz` files that `numpy.load` opens.
//!
//! | array | dtype | shape | meaning |
//! |---|---|---|---|
//! | `obs` | float32 | (N, obs_dim) | observation before each step |
//! | `actions` | int64 / float32 | (N,) / (N, act_dim) | action taken: an index for a discrete space, a vector (as stepped, inside the bounds) for a box |
//! | `rewards` | float32 | (N,) | environment reward |
//! | `next_obs` | float32 | (N, obs_dim) | observation after the step (the final one at an episode's end) |
//! | `terminated` | bool | (N,) | the episode reached a terminal state at this step |
//! | `truncated` | bool | (N,) | the episode was cut by the time limit at this step |
//! | `episode_returns` | float64 | (E,) | return of each episode |
//! | `episode_lengths` | int64 | (E,) | length of each episode; transitions are stored episode after episode |
//! | `metadata` | uint8 | (bytes,) | UTF-8 JSON [`DemoMeta`]: `json.loads(d["metadata"].tobytes())` |

use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::eval::Episodes;
use crate::{Error, Result};
use candle_core::Tensor;
use imitate_envs::Space;
use ndarray::{Array, Array1, Array2, Dimension, Ix1, Ix2};
use ndarray_npy::{NpzReader, NpzWriter, ReadableElement};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the file layout above.
pub const FORMAT_VERSION: u32 = 1;

/// What the `metadata` array says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoMeta {
    /// File layout version.
    pub format_version: u32,
    /// Gymnasium id of the environment.
    pub env_id: String,
    /// Observation width.
    pub obs_dim: usize,
    /// The environment's action space.
    pub action_space: Space,
    /// Mean return of the demonstrations' episodes: the expert's score (normalised 1.0).
    pub expert_return: f64,
    /// Standard deviation of those returns.
    pub expert_return_std: f64,
    /// Seed of the first episode (episode `k` was reset with `seed + k`).
    pub seed: u64,
    /// Number of episodes.
    pub episodes: usize,
    /// Whether the expert acted greedily.
    pub deterministic: bool,
    /// Directory of the expert policy.
    pub expert: Option<PathBuf>,
    /// Version of `imitate` that wrote the file.
    pub imitate_version: String,
}

/// A set of expert episodes, stored flat.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstrations {
    /// Metadata.
    pub meta: DemoMeta,
    /// `(N, obs_dim)` row-major.
    pub obs: Vec<f32>,
    /// Flat action rows, `(N * width)`: the index for a discrete space (exact as `f32`), the
    /// vector for a box.
    pub actions: Vec<f32>,
    /// `(N,)`.
    pub rewards: Vec<f32>,
    /// `(N, obs_dim)` row-major.
    pub next_obs: Vec<f32>,
    /// `(N,)`.
    pub terminated: Vec<bool>,
    /// `(N,)`.
    pub truncated: Vec<bool>,
    /// `(E,)`.
    pub episode_returns: Vec<f64>,
    /// `(E,)`.
    pub episode_lengths: Vec<i64>,
}

impl Demonstrations {
    /// Builds demonstrations from recorded episodes.
    pub fn from_episodes(
        eps: &Episodes,
        env_id: &str,
        obs_dim: usize,
        action_space: Space,
        seed: u64,
        deterministic: bool,
        expert: Option<PathBuf>,
    ) -> Self {
        let mut d = Self::empty(env_id, obs_dim, action_space, seed, deterministic, expert);
        d.append_episodes(eps);
        let (m, s) = crate::eval::mean_std(&eps.returns);
        d.meta.expert_return = m;
        d.meta.expert_return_std = s;
        d
    }

    /// Records `episodes` episodes of `actor` on `env_id` (greedy if `deterministic`, else
    /// sampling from a generator seeded by `seed`), episode `k` reset with `seed + k`.
    ///
    /// The actor runs on the reproducible kernels ([`crate::nn::KernelPath::Reproducible`])
    /// whatever the process uses: with the native ones the expert's actions, and so the
    /// demonstrations, would depend on the CPU (three sets of HalfCheetah-v5 demonstrations of
    /// the same expert and seed, of returns 8,543, 8,552 and 8,585, came from three machines).
    pub fn record(
        actor: &crate::policy::Actor,
        env_id: &str,
        episodes: usize,
        seed: u64,
        deterministic: bool,
        expert: Option<PathBuf>,
    ) -> Result<Self> {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xde40);
        let eps = crate::nn::with_kernel_path(crate::nn::KernelPath::Reproducible, || {
            crate::eval::run_episodes(env_id, episodes, seed, true, &mut |obs| {
                let r = if deterministic { None } else { Some(&mut rng) };
                Ok(actor.act(obs, r)?.0)
            })
        })?;
        let (obs_dim, space) = (actor.spec.obs_dim, actor.spec.action_space.clone());
        Ok(Self::from_episodes(
            &eps,
            env_id,
            obs_dim,
            space,
            seed,
            deterministic,
            expert,
        ))
    }

    /// A SHA-256 digest of the transitions (every array but the metadata, in the file's
    /// order, with their lengths), as lowercase hex: equal for the same demonstrations
    /// whatever their file's compression or metadata.
    pub fn digest(&self) -> String {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        let mut buf = Vec::with_capacity(4 * 4096);
        let mut floats = |v: &[f32]| {
            h.update((v.len() as u64).to_le_bytes());
            for chunk in v.chunks(4096) {
                buf.clear();
                chunk.iter().for_each(|x| buf.extend(x.to_le_bytes()));
                h.update(&buf);
            }
        };
        floats(&self.obs);
        floats(&self.actions);
        floats(&self.rewards);
        floats(&self.next_obs);
        for flags in [&self.terminated, &self.truncated] {
            h.update((flags.len() as u64).to_le_bytes());
            h.update(flags.iter().map(|&b| b as u8).collect::<Vec<u8>>());
        }
        h.update((self.episode_lengths.len() as u64).to_le_bytes());
        self.episode_lengths
            .iter()
            .for_each(|l| h.update(l.to_le_bytes()));
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// No transitions yet, with the metadata given (no episodes, an expert return of 0).
    pub fn empty(
        env_id: &str,
        obs_dim: usize,
        action_space: Space,
        seed: u64,
        deterministic: bool,
        expert: Option<PathBuf>,
    ) -> Self {
        Demonstrations {
            meta: DemoMeta {
                format_version: FORMAT_VERSION,
                env_id: env_id.into(),
                obs_dim,
                action_space,
                expert_return: 0.0,
                expert_return_std: 0.0,
                seed,
                episodes: 0,
                deterministic,
                expert,
                imitate_version: crate::VERSION.into(),
            },
            obs: vec![],
            actions: vec![],
            rewards: vec![],
            next_obs: vec![],
            terminated: vec![],
            truncated: vec![],
            episode_returns: vec![],
            episode_lengths: vec![],
        }
    }

    /// Appends the recorded episodes of `eps` (their transitions, returns and lengths) after
    /// those held, counting them in `meta.episodes`; the expert's return is left as it is.
    pub fn append_episodes(&mut self, eps: &Episodes) {
        for ep in &eps.transitions {
            for t in ep {
                self.obs.extend_from_slice(&t.obs);
                self.actions.extend_from_slice(&t.action);
                self.rewards.push(t.reward as f32);
                self.next_obs.extend_from_slice(&t.next_obs);
                self.terminated.push(t.terminated);
                self.truncated.push(t.truncated);
            }
        }
        self.episode_returns.extend_from_slice(&eps.returns);
        self.episode_lengths
            .extend(eps.lengths.iter().map(|&l| l as i64));
        self.meta.episodes += eps.transitions.len();
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether there are no transitions.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Floats per action row (1 for a discrete index).
    pub fn act_width(&self) -> usize {
        self.meta.action_space.flat_dim()
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.meta.obs_dim
    }

    /// `(start, end)` transition ranges of each episode.
    pub fn episode_ranges(&self) -> Vec<(usize, usize)> {
        let mut start = 0;
        self.episode_lengths
            .iter()
            .map(|&l| {
                let r = (start, start + l as usize);
                start += l as usize;
                r
            })
            .collect()
    }

    /// Writes the `.npz` atomically (to a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<()> {
        let n = self.len();
        let d = self.obs_dim();
        let err = |e: &dyn std::fmt::Display| Error::bad_file(path, format!("cannot write: {e}"));
        let meta = serde_json::to_vec(&self.meta).map_err(|e| err(&e))?;
        let mut buf = std::io::Cursor::new(Vec::new());
        {
            let mut w = NpzWriter::new(&mut buf);
            let obs = Array2::from_shape_vec((n, d), self.obs.clone()).map_err(|e| err(&e))?;
            let next =
                Array2::from_shape_vec((n, d), self.next_obs.clone()).map_err(|e| err(&e))?;
            w.add_array("obs", &obs).map_err(|e| err(&e))?;
            match self.meta.action_space {
                Space::Discrete { .. } => {
                    let idx: Vec<i64> = self.actions.iter().map(|&a| a as i64).collect();
                    w.add_array("actions", &Array1::from(idx))
                        .map_err(|e| err(&e))?;
                }
                Space::Box { .. } => {
                    let a = Array2::from_shape_vec((n, self.act_width()), self.actions.clone())
                        .map_err(|e| err(&e))?;
                    w.add_array("actions", &a).map_err(|e| err(&e))?;
                }
            }
            w.add_array("rewards", &Array1::from(self.rewards.clone()))
                .map_err(|e| err(&e))?;
            w.add_array("next_obs", &next).map_err(|e| err(&e))?;
            w.add_array("terminated", &Array1::from(self.terminated.clone()))
                .map_err(|e| err(&e))?;
            w.add_array("truncated", &Array1::from(self.truncated.clone()))
                .map_err(|e| err(&e))?;
            w.add_array(
                "episode_returns",
                &Array1::from(self.episode_returns.clone()),
            )
            .map_err(|e| err(&e))?;
            w.add_array(
                "episode_lengths",
                &Array1::from(self.episode_lengths.clone()),
            )
            .map_err(|e| err(&e))?;
            w.add_array("metadata", &Array1::from(meta))
                .map_err(|e| err(&e))?;
            w.finish().map_err(|e| err(&e))?;
        }
        crate::io::write_atomic(path, &buf.into_inner())
    }

    /// Reads and validates a `.npz`: every array present with the documented dtype and shape,
    /// consistent lengths, finite values, actions inside the action space, at least one episode.
    /// With `expect_env`, the file must be for that environment. Errors name the file and field.
    /// Stored and deflated members (`np.savez`, `np.savez_compressed`) are both read.
    pub fn load(path: &Path, expect_env: Option<&str>) -> Result<Self> {
        if path.is_dir() {
            return Err(Error::bad_file(path, "is a directory, not a .npz file"));
        }
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut z = NpzReader::new(file)
            .map_err(|e| Error::bad_file(path, format!("not a readable .npz (zip) file: {e}")))?;
        check_array_names(&mut z, path)?;
        let meta = read_meta(&mut z, path, expect_env)?;
        let arrays = RawArrays::read(&mut z, path, &meta.action_space)?;
        arrays.check_lengths(path, meta.obs_dim)?;
        arrays.check_finite(path)?;
        let d = arrays.into_demonstrations(meta);
        d.check_episode_ends(path)?;
        Ok(d)
    }

    /// Checks that every episode ends at its recorded length: no `terminated` or `truncated`
    /// flag before its last transition.
    fn check_episode_ends(&self, path: &Path) -> Result<()> {
        for (k, (s, e)) in self.episode_ranges().into_iter().enumerate() {
            if self.terminated[s..e - 1]
                .iter()
                .chain(&self.truncated[s..e - 1])
                .any(|&x| x)
            {
                return Err(Error::bad_file(path, format!(
                    "episode {k} ends before its recorded length (`terminated`/`truncated` set inside it)"
                )));
            }
        }
        Ok(())
    }

    /// Checks that these demonstrations fit an environment's spaces.
    pub fn check_env(&self, obs_dim: usize, action_space: &Space, path: &Path) -> Result<()> {
        if self.meta.obs_dim != obs_dim || &self.meta.action_space != action_space {
            return Err(Error::bad_file(
                path,
                format!(
                    "metadata: observation width {} / action space {:?} do not match `{}` ({} / {:?})",
                    self.meta.obs_dim, self.meta.action_space, self.meta.env_id, obs_dim, action_space
                ),
            ));
        }
        Ok(())
    }
}

/// The arrays a demonstrations file must hold.
const ARRAY_NAMES: [&str; 9] = [
    "obs",
    "actions",
    "rewards",
    "next_obs",
    "terminated",
    "truncated",
    "episode_returns",
    "episode_lengths",
    "metadata",
];

/// A demonstrations file being read.
type Npz = NpzReader<std::fs::File>;

/// Fails, listing what the file holds, unless every array of [`ARRAY_NAMES`] is present.
fn check_array_names(z: &mut Npz, path: &Path) -> Result<()> {
    let names = z
        .names()
        .map_err(|e| Error::bad_file(path, format!("corrupt .npz: {e}")))?;
    for want in ARRAY_NAMES {
        if !names.iter().any(|n| n == want) {
            return Err(Error::bad_file(
                path,
                format!("missing array `{want}` (found: {})", names.join(", ")),
            ));
        }
    }
    Ok(())
}

/// Reads array `name` with element type `T` and dimension `D`; `what` describes the expected
/// dtype and shape in the error.
fn read_array<T: ReadableElement, D: Dimension>(
    z: &mut Npz,
    path: &Path,
    name: &str,
    what: &str,
) -> Result<Array<T, D>> {
    z.by_name::<ndarray::OwnedRepr<T>, D>(name)
        .map_err(|e| Error::bad_file(path, format!("array `{name}` must be {what} ({e})")))
}

/// Reads the `metadata` array and checks its format version and, with `expect_env`, its
/// environment.
fn read_meta(z: &mut Npz, path: &Path, expect_env: Option<&str>) -> Result<DemoMeta> {
    let bad = |msg: String| Error::bad_file(path, msg);
    let meta_bytes = read_array::<u8, Ix1>(z, path, "metadata", "uint8 bytes of JSON")?;
    let meta: DemoMeta = serde_json::from_slice(&meta_bytes.to_vec())
        .map_err(|e| bad(format!("array `metadata` is not valid metadata JSON: {e}")))?;
    if meta.format_version != FORMAT_VERSION {
        return Err(bad(format!(
            "metadata field `format_version` is {}, this version reads {FORMAT_VERSION}",
            meta.format_version
        )));
    }
    if let Some(env) = expect_env {
        if meta.env_id != env {
            return Err(bad(format!(
                "metadata field `env_id`: demonstrations are for `{}`, not `{env}`",
                meta.env_id
            )));
        }
    }
    Ok(meta)
}

/// Reads the `actions` array of `n` transitions in `space`, as flat rows.
fn read_actions(z: &mut Npz, path: &Path, space: &Space, n: usize) -> Result<Vec<f32>> {
    match space {
        Space::Discrete { n: k } => read_discrete_actions(z, path, *k, n),
        Space::Box { low, high } => read_box_actions(z, path, low, high, n),
    }
}

/// Reads `n` action indices, each below `k`.
fn read_discrete_actions(z: &mut Npz, path: &Path, k: usize, n: usize) -> Result<Vec<f32>> {
    let a = read_array::<i64, Ix1>(
        z,
        path,
        "actions",
        "int64 of shape (N,) for a discrete space",
    )?;
    if a.len() != n {
        return Err(Error::bad_file(
            path,
            format!("array `actions` has {} entries, `rewards` has {n}", a.len()),
        ));
    }
    if let Some((i, v)) = a.iter().enumerate().find(|(_, &v)| v < 0 || v >= k as i64) {
        return Err(Error::bad_file(
            path,
            format!("array `actions` holds {v} at index {i}, outside Discrete({k})"),
        ));
    }
    Ok(a.iter().map(|&v| v as f32).collect())
}

/// Reads `n` action vectors, each finite and inside `low..=high`.
fn read_box_actions(
    z: &mut Npz,
    path: &Path,
    low: &[f32],
    high: &[f32],
    n: usize,
) -> Result<Vec<f32>> {
    let a = read_array::<f32, Ix2>(
        z,
        path,
        "actions",
        "float32 of shape (N, act_dim) for a Box space",
    )?;
    if a.dim() != (n, low.len()) {
        return Err(Error::bad_file(
            path,
            format!(
                "array `actions` has shape {:?}, expected ({n}, {})",
                a.shape(),
                low.len()
            ),
        ));
    }
    let flat: Vec<f32> = a.iter().copied().collect();
    if let Some((i, v)) = flat.iter().enumerate().find(|(i, v)| {
        let j = i % low.len();
        !v.is_finite() || **v < low[j] || **v > high[j]
    }) {
        return Err(Error::bad_file(
            path,
            format!(
            "array `actions` holds {v} at flat index {i}, not finite or outside the action bounds"
        ),
        ));
    }
    Ok(flat)
}

/// Fails naming the first value of `values` (array `name`, flattened) that is not finite.
fn check_finite(path: &Path, name: &str, values: &mut dyn Iterator<Item = f64>) -> Result<()> {
    if let Some((i, v)) = values.enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::bad_file(
            path,
            format!("array `{name}` holds {v} at flat index {i}"),
        ));
    }
    Ok(())
}

/// The arrays of a demonstrations file as read, each with its dtype and rank checked, the
/// actions also against the action space, before the others are checked against each other.
struct RawArrays {
    obs: Array2<f32>,
    next_obs: Array2<f32>,
    rewards: Array1<f32>,
    actions: Vec<f32>,
    terminated: Array1<bool>,
    truncated: Array1<bool>,
    episode_returns: Array1<f64>,
    episode_lengths: Array1<i64>,
}

impl RawArrays {
    /// Reads every array but `metadata`; N, the number of transitions, is the length of
    /// `rewards`.
    fn read(z: &mut Npz, path: &Path, action_space: &Space) -> Result<Self> {
        let obs = read_array(z, path, "obs", "float32 of shape (N, obs_dim)")?;
        let next_obs = read_array(z, path, "next_obs", "float32 of shape (N, obs_dim)")?;
        let rewards: Array1<f32> = read_array(z, path, "rewards", "float32 of shape (N,)")?;
        let actions = read_actions(z, path, action_space, rewards.len())?;
        Ok(Self {
            obs,
            next_obs,
            actions,
            rewards,
            terminated: read_array(z, path, "terminated", "bool of shape (N,)")?,
            truncated: read_array(z, path, "truncated", "bool of shape (N,)")?,
            episode_returns: read_array(z, path, "episode_returns", "float64 of shape (E,)")?,
            episode_lengths: read_array(z, path, "episode_lengths", "int64 of shape (E,)")?,
        })
    }

    /// Checks that the dataset is not empty and that the shapes agree: N transitions of width
    /// `obs_dim`, E episodes of positive lengths summing to N.
    fn check_lengths(&self, path: &Path, obs_dim: usize) -> Result<()> {
        let bad = |msg: String| Error::bad_file(path, msg);
        let n = self.rewards.len();
        if n == 0 || self.episode_lengths.is_empty() {
            return Err(bad(
                "the dataset is empty: no transitions or no episodes".into()
            ));
        }
        for (name, arr) in [("obs", &self.obs), ("next_obs", &self.next_obs)] {
            if arr.dim() != (n, obs_dim) {
                return Err(bad(format!(
                    "array `{name}` has shape {:?}, expected ({n}, {obs_dim}) (N from `rewards`, obs_dim from metadata)",
                    arr.shape(),
                )));
            }
        }
        for (name, len) in [
            ("terminated", self.terminated.len()),
            ("truncated", self.truncated.len()),
        ] {
            if len != n {
                return Err(bad(format!(
                    "array `{name}` has {len} entries, `actions` has {n}"
                )));
            }
        }
        self.check_episode_lengths(path)
    }

    /// Checks that there are as many episode returns as lengths, and that the lengths are
    /// positive and sum to the number of transitions.
    fn check_episode_lengths(&self, path: &Path) -> Result<()> {
        let bad = |msg: String| Error::bad_file(path, msg);
        let (returns, lengths) = (&self.episode_returns, &self.episode_lengths);
        if returns.len() != lengths.len() {
            return Err(bad(format!(
                "array `episode_returns` has {} entries, `episode_lengths` has {}",
                returns.len(),
                lengths.len()
            )));
        }
        if let Some(l) = lengths.iter().find(|&&l| l <= 0) {
            return Err(bad(format!(
                "array `episode_lengths` holds a non-positive length {l}"
            )));
        }
        let total: i64 = lengths.iter().sum();
        let n = self.rewards.len();
        if total as usize != n {
            return Err(bad(format!(
                "array `episode_lengths` sums to {total}, but there are {n} transitions"
            )));
        }
        Ok(())
    }

    /// Checks that the observations, rewards and episode returns are finite.
    fn check_finite(&self, path: &Path) -> Result<()> {
        check_finite(path, "obs", &mut self.obs.iter().map(|&x| x as f64))?;
        check_finite(
            path,
            "next_obs",
            &mut self.next_obs.iter().map(|&x| x as f64),
        )?;
        check_finite(path, "rewards", &mut self.rewards.iter().map(|&x| x as f64))?;
        check_finite(
            path,
            "episode_returns",
            &mut self.episode_returns.iter().copied(),
        )
    }

    /// The demonstrations these arrays hold, flattened row-major.
    fn into_demonstrations(self, meta: DemoMeta) -> Demonstrations {
        Demonstrations {
            meta,
            obs: self.obs.iter().copied().collect(),
            actions: self.actions,
            rewards: self.rewards.to_vec(),
            next_obs: self.next_obs.iter().copied().collect(),
            terminated: self.terminated.to_vec(),
            truncated: self.truncated.to_vec(),
            episode_returns: self.episode_returns.to_vec(),
            episode_lengths: self.episode_lengths.to_vec(),
        }
    }
}

/// Demonstrations in a checkpoint (DAgger's aggregate dataset): every array as a tensor under
/// `name/` (flags as `u8`), the metadata as field `name`; restoring checks the lengths agree.
impl Checkpointed for Demonstrations {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        let dev = crate::nn::device();
        let flags = |b: &[bool]| b.iter().map(|&x| x as u8).collect::<Vec<u8>>();
        let (n, e) = (self.len(), self.episode_lengths.len());
        let t = &mut ck.tensors;
        let mut put = |k: &str, v: Tensor| t.insert(format!("{name}/{k}"), v);
        put("obs", Tensor::from_slice(&self.obs, self.obs.len(), &dev)?);
        put(
            "actions",
            Tensor::from_slice(&self.actions, self.actions.len(), &dev)?,
        );
        put("rewards", Tensor::from_slice(&self.rewards, n, &dev)?);
        put(
            "next_obs",
            Tensor::from_slice(&self.next_obs, self.next_obs.len(), &dev)?,
        );
        put(
            "terminated",
            Tensor::from_vec(flags(&self.terminated), n, &dev)?,
        );
        put(
            "truncated",
            Tensor::from_vec(flags(&self.truncated), n, &dev)?,
        );
        put(
            "episode_returns",
            Tensor::from_slice(&self.episode_returns, e, &dev)?,
        );
        put(
            "episode_lengths",
            Tensor::from_slice(&self.episode_lengths, e, &dev)?,
        );
        ck.set(name, &self.meta)
    }

    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let get =
            |k: &str| -> Result<Tensor> { Ok(ck.tensor(&format!("{name}/{k}"))?.flatten_all()?) };
        let flags = |k: &str| -> Result<Vec<bool>> {
            Ok(get(k)?
                .to_vec1::<u8>()?
                .into_iter()
                .map(|x| x != 0)
                .collect())
        };
        let d = Demonstrations {
            meta: ck.parse(name)?,
            obs: get("obs")?.to_vec1::<f32>()?,
            actions: get("actions")?.to_vec1::<f32>()?,
            rewards: get("rewards")?.to_vec1::<f32>()?,
            next_obs: get("next_obs")?.to_vec1::<f32>()?,
            terminated: flags("terminated")?,
            truncated: flags("truncated")?,
            episode_returns: get("episode_returns")?.to_vec1::<f64>()?,
            episode_lengths: get("episode_lengths")?.to_vec1::<i64>()?,
        };
        let n = d.len();
        let lengths_sum: i64 = d.episode_lengths.iter().sum();
        let consistent = d.obs.len() == n * d.obs_dim()
            && d.next_obs.len() == n * d.obs_dim()
            && d.actions.len() == n * d.act_width()
            && d.terminated.len() == n
            && d.truncated.len() == n
            && d.episode_returns.len() == d.episode_lengths.len()
            && lengths_sum == n as i64;
        if !consistent {
            return Err(ck.bad(format!(
                "the arrays of `{name}` disagree on the number of transitions"
            )));
        }
        *self = d;
        Ok(())
    }
}
