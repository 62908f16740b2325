//! The demonstrations file: round trip, and every kind of bad input gets an error naming the
//! file and the field.

use imitate::eval::{self, Episodes, Transition};
use imitate::imitation::Demonstrations;
use imitate::nn::{with_kernel_path, KernelPath};
use imitate::policy::Actor;
use imitate_envs::Space;
use ndarray::{Array1, Array2};
use ndarray_npy::NpzWriter;
use std::path::Path;

mod mutate;

fn sample() -> Demonstrations {
    // Two episodes of different lengths (3 and 2 steps), the second truncated.
    let mut eps = Episodes::default();
    for (k, len) in [3usize, 2].into_iter().enumerate() {
        let mut ep = Vec::new();
        for t in 0..len {
            let o = vec![k as f32, t as f32, 0.5, -0.5];
            ep.push(Transition {
                obs: o.clone(),
                action: vec![(t % 2) as f32],
                reward: 1.0,
                next_obs: o.iter().map(|x| x + 1.0).collect(),
                terminated: k == 0 && t + 1 == len,
                truncated: k == 1 && t + 1 == len,
            });
        }
        eps.returns.push(len as f64);
        eps.lengths.push(len);
        eps.transitions.push(ep);
    }
    Demonstrations::from_episodes(
        &eps,
        "CartPole-v1",
        4,
        Space::Discrete { n: 2 },
        7,
        true,
        None,
    )
}

fn dir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

#[test]
fn round_trip_keeps_every_array_and_the_metadata() {
    let d = dir();
    let p = d.path().join("demos.npz");
    let demos = sample();
    demos.save(&p).expect("save");
    let back = Demonstrations::load(&p, Some("CartPole-v1")).expect("load");
    assert_eq!(back, demos);
    assert_eq!(back.meta.expert_return, 2.5);
    assert_eq!(back.episode_ranges(), vec![(0, 3), (3, 5)]);
    // numpy's layout: one `NAME.npy` member per array.
    let bytes = std::fs::read(&p).expect("read");
    let text = String::from_utf8_lossy(&bytes);
    for name in [
        "obs.npy",
        "actions.npy",
        "next_obs.npy",
        "terminated.npy",
        "metadata.npy",
    ] {
        assert!(text.contains(name), "{name} member");
    }
}

/// The digest is SHA-256 over the arrays' little-endian bytes, each after its length (as a
/// `u64`), in the file's order: the value below is Python's
/// `hashlib.sha256` of that layout of [`sample`] (README, "Demonstrations").
#[test]
fn the_digest_is_sha256_of_the_transitions_and_survives_a_round_trip() {
    let demos = sample();
    assert_eq!(
        demos.digest(),
        "e47f716602930b4c2bfc68b6aa05f90003a2254357eb6ca80bd8445cfaade813"
    );
    let d = dir();
    let p = d.path().join("demos.npz");
    demos.save(&p).expect("save");
    let mut back = Demonstrations::load(&p, Some("CartPole-v1")).expect("load");
    assert_eq!(back.digest(), demos.digest());
    // The metadata is not part of it; one action is.
    back.meta.seed += 1;
    assert_eq!(back.digest(), demos.digest());
    back.actions[1] = 0.0;
    assert_ne!(back.digest(), demos.digest());
}

/// Recording runs the expert on the reproducible kernels whatever the process chose: with the
/// native ones its episodes differ (checked first, so that the test can fail), while the
/// recorded demonstrations are the same bits under either choice.
#[test]
fn recorded_demonstrations_do_not_depend_on_the_kernel_path() {
    let expert =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/LunarLanderContinuous-v3");
    let (actor, meta) = Actor::load(&expert).expect("the committed expert");
    let env = meta.env_id.as_str();
    let rollout = |path| {
        with_kernel_path(path, || {
            eval::run_episodes(env, 2, 0, true, &mut |o| Ok(actor.act(o, None)?.0))
                .expect("episodes")
        })
    };
    let (native, fixed) = (
        rollout(KernelPath::Native),
        rollout(KernelPath::Reproducible),
    );
    assert_ne!(
        native.returns, fixed.returns,
        "the kernel paths differ on this expert"
    );
    let record = |path| {
        with_kernel_path(path, || {
            Demonstrations::record(&actor, env, 2, 0, true, None).expect("record")
        })
    };
    let (a, b) = (record(KernelPath::Native), record(KernelPath::Reproducible));
    assert_eq!(a, b);
    assert_eq!(a.episode_returns, fixed.returns);
}

/// `np.savez_compressed` files (deflated members) load like stored ones.
#[test]
fn compressed_files_load() {
    let d = dir();
    let p = d.path().join("compressed.npz");
    write_npz(&p, true, &[], |_| {});
    let bytes = std::fs::read(&p).expect("read");
    // The first local file header's compression method (offset 8): 8 is deflate.
    assert_eq!(&bytes[8..10], &[8, 0], "the member is deflated");
    let back = Demonstrations::load(&p, Some("CartPole-v1")).expect("load");
    assert_eq!(back, sample());
}

/// A directory given as the file is named as such, not as a zip error.
#[test]
fn a_directory_is_not_a_demonstrations_file() {
    let d = dir();
    let msg = load_err(d.path(), None);
    assert!(msg.contains("is a directory"), "{msg}");
    assert!(!msg.contains("zip"), "{msg}");
}

/// Writes an npz with the given arrays, overriding or dropping some of the good ones.
fn write_variant(path: &Path, drop: &[&str], edit: impl FnOnce(&mut NpzWriter<std::fs::File>)) {
    write_npz(path, false, drop, edit)
}

/// [`write_variant`], stored (as `np.savez`) or deflated (as `np.savez_compressed`).
fn write_npz(
    path: &Path,
    compressed: bool,
    drop: &[&str],
    edit: impl FnOnce(&mut NpzWriter<std::fs::File>),
) {
    let good = sample();
    let f = std::fs::File::create(path).expect("create");
    let mut w = if compressed {
        NpzWriter::new_compressed(f)
    } else {
        NpzWriter::new(f)
    };
    let n = good.len();
    let keep = |name: &str| !drop.contains(&name);
    if keep("obs") {
        w.add_array(
            "obs",
            &Array2::from_shape_vec((n, 4), good.obs.clone()).expect("s"),
        )
        .expect("w");
    }
    if keep("actions") {
        let idx: Vec<i64> = good.actions.iter().map(|&a| a as i64).collect();
        w.add_array("actions", &Array1::from(idx)).expect("w");
    }
    if keep("rewards") {
        w.add_array("rewards", &Array1::from(good.rewards.clone()))
            .expect("w");
    }
    if keep("next_obs") {
        w.add_array(
            "next_obs",
            &Array2::from_shape_vec((n, 4), good.next_obs.clone()).expect("s"),
        )
        .expect("w");
    }
    if keep("terminated") {
        w.add_array("terminated", &Array1::from(good.terminated.clone()))
            .expect("w");
    }
    if keep("truncated") {
        w.add_array("truncated", &Array1::from(good.truncated.clone()))
            .expect("w");
    }
    if keep("episode_returns") {
        w.add_array(
            "episode_returns",
            &Array1::from(good.episode_returns.clone()),
        )
        .expect("w");
    }
    if keep("episode_lengths") {
        w.add_array(
            "episode_lengths",
            &Array1::from(good.episode_lengths.clone()),
        )
        .expect("w");
    }
    if keep("metadata") {
        let meta = serde_json::to_vec(&good.meta).expect("json");
        w.add_array("metadata", &Array1::from(meta)).expect("w");
    }
    edit(&mut w);
    w.finish().expect("finish");
}

fn load_err(path: &Path, env: Option<&str>) -> String {
    Demonstrations::load(path, env)
        .expect_err("must be rejected")
        .to_string()
}

fn assert_names(msg: &str, path: &Path, field: &str) {
    assert!(
        msg.contains(&path.display().to_string()),
        "names the file: {msg}"
    );
    assert!(msg.contains(field), "names `{field}`: {msg}");
}

#[test]
fn missing_arrays_are_named() {
    let d = dir();
    for name in [
        "obs",
        "actions",
        "next_obs",
        "terminated",
        "episode_lengths",
        "metadata",
    ] {
        let p = d.path().join(format!("no_{name}.npz"));
        write_variant(&p, &[name], |_| {});
        assert_names(&load_err(&p, None), &p, &format!("`{name}`"));
    }
}

#[test]
fn wrong_dtypes_and_shapes_are_named() {
    let d = dir();
    let n = sample().len();
    let p = d.path().join("obs_f64.npz");
    write_variant(&p, &["obs"], |w| {
        w.add_array("obs", &Array2::<f64>::zeros((n, 4)))
            .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`obs`");

    let p = d.path().join("obs_shape.npz");
    write_variant(&p, &["obs"], |w| {
        w.add_array("obs", &Array2::<f32>::zeros((n, 3)))
            .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`obs`");

    let p = d.path().join("actions_float.npz");
    write_variant(&p, &["actions"], |w| {
        w.add_array("actions", &Array1::<f32>::zeros(n)).expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`actions`");

    let p = d.path().join("rewards_short.npz");
    write_variant(&p, &["rewards"], |w| {
        w.add_array("rewards", &Array1::<f32>::zeros(n - 1))
            .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`rewards`");

    let p = d.path().join("lengths_sum.npz");
    write_variant(&p, &["episode_lengths"], |w| {
        w.add_array("episode_lengths", &Array1::from(vec![3i64, 3]))
            .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`episode_lengths`");

    let p = d.path().join("action_range.npz");
    write_variant(&p, &["actions"], |w| {
        w.add_array("actions", &Array1::from(vec![0i64, 1, 2, 0, 1]))
            .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`actions`");
}

#[test]
fn non_finite_values_are_rejected() {
    let d = dir();
    let good = sample();
    let p = d.path().join("nan.npz");
    let mut obs = good.obs.clone();
    obs[5] = f32::NAN;
    write_variant(&p, &["obs"], |w| {
        w.add_array(
            "obs",
            &Array2::from_shape_vec((good.len(), 4), obs).expect("s"),
        )
        .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`obs`");
    let p = d.path().join("inf.npz");
    write_variant(&p, &["rewards"], |w| {
        w.add_array(
            "rewards",
            &Array1::from(vec![1.0f32, f32::INFINITY, 1.0, 1.0, 1.0]),
        )
        .expect("w");
    });
    assert_names(&load_err(&p, None), &p, "`rewards`");
}

#[test]
fn empty_corrupt_truncated_and_foreign_files_are_rejected() {
    let d = dir();
    let good = sample();
    let p = d.path().join("empty.npz");
    {
        let mut w = NpzWriter::new(std::fs::File::create(&p).expect("c"));
        w.add_array("obs", &Array2::<f32>::zeros((0, 4)))
            .expect("w");
        w.add_array("next_obs", &Array2::<f32>::zeros((0, 4)))
            .expect("w");
        for name in ["actions", "episode_lengths"] {
            w.add_array(name, &Array1::<i64>::zeros(0)).expect("w");
        }
        w.add_array("rewards", &Array1::<f32>::zeros(0)).expect("w");
        w.add_array("episode_returns", &Array1::<f64>::zeros(0))
            .expect("w");
        for name in ["terminated", "truncated"] {
            w.add_array(name, &Array1::<bool>::from(vec![])).expect("w");
        }
        w.add_array(
            "metadata",
            &Array1::from(serde_json::to_vec(&good.meta).expect("j")),
        )
        .expect("w");
        w.finish().expect("f");
    }
    assert_names(&load_err(&p, None), &p, "empty");

    let p = d.path().join("garbage.npz");
    std::fs::write(&p, b"this is not a zip file").expect("write");
    assert_names(&load_err(&p, None), &p, ".npz");

    let full = d.path().join("full.npz");
    good.save(&full).expect("save");
    let bytes = std::fs::read(&full).expect("read");
    let p = d.path().join("truncated.npz");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).expect("write");
    let msg = load_err(&p, None);
    assert!(msg.contains(&p.display().to_string()), "{msg}");

    let msg = load_err(&full, Some("LunarLander-v3"));
    assert_names(&msg, &full, "env_id");
    assert!(msg.contains("CartPole-v1"));

    let missing = d.path().join("nope.npz");
    assert!(load_err(&missing, None).contains("nope.npz"));
}

#[test]
fn saving_is_atomic_and_never_leaves_partial_files() {
    let d = dir();
    let p = d.path().join("demos.npz");
    sample().save(&p).expect("save");
    let before = std::fs::read(&p).expect("read");
    // Saving into a path whose parent is a file fails without touching anything else.
    let bad = p.join("inner.npz");
    assert!(sample().save(&bad).is_err());
    assert_eq!(std::fs::read(&p).expect("read"), before);
    let leftovers: Vec<_> = std::fs::read_dir(d.path())
        .expect("ls")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

/// The members of a zip archive, in order: (name, bytes).
fn members(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).expect("zip");
    (0..z.len())
        .map(|i| {
            let mut f = z.by_index(i).expect("member");
            let mut data = Vec::new();
            std::io::Read::read_to_end(&mut f, &mut data).expect("read member");
            (f.name().to_string(), data)
        })
        .collect()
}

/// A zip archive of `members`, stored or deflated, with correct checksums: what is mutated
/// inside reaches the array and metadata parsers instead of failing the CRC check.
fn zip_members(members: &[(String, Vec<u8>)], deflated: bool) -> Vec<u8> {
    use std::io::Write;
    let method = if deflated {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let options = zip::write::SimpleFileOptions::default().compression_method(method);
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, data) in members {
        w.start_file(name.as_str(), options).expect("start");
        w.write_all(data).expect("write");
    }
    w.finish().expect("finish").into_inner()
}

/// Loads `path`, failing the test (naming the mutation) if the loader panics.
fn loads_without_panic(path: &Path, case: usize) -> bool {
    match std::panic::catch_unwind(|| Demonstrations::load(path, None)) {
        Ok(result) => result.is_ok(),
        Err(_) => panic!("mutation {case}: the loader panicked (file kept at {path:?})"),
    }
}

/// Fuzzing: thousands of seeded mutations of a good file (of the zip container, of one array
/// inside a valid container, and of the metadata JSON) give an error or a load, never a panic
/// or an allocation abort (which would kill this test's process).
#[test]
fn mutated_files_never_panic_the_loader() {
    use rand::{Rng, SeedableRng};
    let d = dir();
    let (stored, deflated) = (d.path().join("s.npz"), d.path().join("d.npz"));
    write_npz(&stored, false, &[], |_| {});
    write_npz(&deflated, true, &[], |_| {});
    let containers = [
        std::fs::read(&stored).expect("read"),
        std::fs::read(&deflated).expect("read"),
    ];
    let arrays = members(&containers[0]);
    let meta = serde_json::to_value(&sample().meta).expect("json");
    let p = d.path().join("mutated.npz");
    assert!(loads_without_panic(&stored, 0) && loads_without_panic(&deflated, 0));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    let (mut loaded, mut refused) = ([0usize; 3], [0usize; 3]);
    for case in 0..4500 {
        let kind = case % 3;
        match kind {
            0 => std::fs::write(&p, mutate::bytes(&mut rng, &containers[case % 2])),
            1 => {
                let mut m = arrays.clone();
                let k = rng.random_range(0..m.len());
                m[k].1 = mutate::bytes(&mut rng, &m[k].1);
                std::fs::write(&p, zip_members(&m, rng.random_bool(0.5)))
            }
            _ => {
                let text = if rng.random_bool(0.5) {
                    serde_json::to_vec(&mutate::json_value(&mut rng, &meta)).expect("json")
                } else {
                    mutate::bytes(&mut rng, &serde_json::to_vec(&meta).expect("json"))
                };
                write_npz(&p, false, &["metadata"], |w| {
                    w.add_array("metadata", &Array1::from(text)).expect("w");
                });
                Ok(())
            }
        }
        .expect("write the mutation");
        if loads_without_panic(&p, case) {
            loaded[kind] += 1;
        } else {
            refused[kind] += 1;
        }
    }
    eprintln!("loaded {loaded:?}, refused {refused:?} (container, array, metadata)");
    assert!(refused.iter().all(|&n| n > 100), "{refused:?}");
    assert!(
        loaded[2] > 0,
        "some metadata edits are harmless: {loaded:?}"
    );
}
