//! The vectorized wrapper: same-step auto-reset, seeding, episode statistics.

use imitate_envs::{make, Action, Env, VecActions, VecEnv};

#[test]
fn vector_env_matches_independent_envs_with_same_step_autoreset() {
    let n = 3;
    let mut venv = VecEnv::new(n, || make("CartPole-v1")).expect("vec env");
    let mut singles: Vec<Box<dyn Env>> =
        (0..n).map(|_| make("CartPole-v1").expect("env")).collect();
    let obs = venv.reset(10).to_vec();
    for (i, e) in singles.iter_mut().enumerate() {
        assert_eq!(
            &obs[i * 4..(i + 1) * 4],
            e.reset(Some(10 + i as u64)).as_slice()
        );
    }
    let mut returns = vec![0.0; n];
    let mut finished = 0;
    for t in 0..400 {
        let actions: Vec<usize> = (0..n).map(|i| (t + i) % 2).collect();
        venv.step(VecActions::Discrete(&actions)).expect("step");
        for (i, e) in singles.iter_mut().enumerate() {
            let s = e.step(Action::Discrete(actions[i])).expect("step");
            returns[i] += s.reward;
            assert_eq!(venv.rewards()[i], s.reward);
            assert_eq!(venv.terminated()[i], s.terminated);
            assert_eq!(venv.truncated()[i], s.truncated);
            if s.terminated || s.truncated {
                // The final observation is kept aside; obs() already holds the next episode's.
                assert_eq!(venv.final_obs(i), s.obs.as_slice());
                let stats = venv
                    .finished()
                    .iter()
                    .find(|f| f.env_index == i)
                    .expect("stats");
                assert_eq!(stats.ret, returns[i]);
                returns[i] = 0.0;
                finished += 1;
                let o = e.reset(None);
                assert_eq!(&venv.obs()[i * 4..(i + 1) * 4], o.as_slice());
            } else {
                assert_eq!(&venv.obs()[i * 4..(i + 1) * 4], s.obs.as_slice());
            }
        }
    }
    assert!(
        finished > 10,
        "alternating actions end episodes quickly ({finished})"
    );
}

#[test]
fn vector_env_rejects_wrong_action_counts_and_step_before_reset() {
    let mut venv = VecEnv::new(2, || make("CartPole-v1")).expect("vec env");
    assert!(venv.step(VecActions::Discrete(&[0, 1])).is_err());
    venv.reset(0);
    assert!(venv.step(VecActions::Discrete(&[0])).is_err());
    assert!(venv.step(VecActions::Discrete(&[0, 5])).is_err());
    assert!(venv.step(VecActions::Discrete(&[0, 1])).is_ok());
}
