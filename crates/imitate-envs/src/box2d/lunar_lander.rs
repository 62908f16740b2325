//! LunarLander-v3, ported line by line from Gymnasium 1.4.0
//! (`gymnasium/envs/box2d/lunar_lander.py`), on the same physics engine: Box2D 2.3 in C++
//! (2.3.1, vendored by the `wrapped2d` crate; Gymnasium's pybox2d 2.3.10 bundles an earlier 2.3
//! revision with the same settings).
//!
//! Two ids:
//!
//! * `LunarLander-v3`: `Discrete(4)` actions (0 nothing, 1 left engine, 2 main engine, 3 right
//!   engine), as `gym.make("LunarLander-v3")`;
//! * `LunarLanderContinuous-v3`: `Box(-1, 1, (2,))` actions (main throttle, lateral throttle),
//!   which Gymnasium 1.x spells `gym.make("LunarLander-v3", continuous=True)` (it has no separate
//!   id any more).
//!
//! Both use Gymnasium's other defaults: `gravity = -10`, and **no wind or turbulence**
//! (`enable_wind=False`); wind is not ported. Particles (the engines' exhaust) are not simulated:
//! Gymnasium only creates them when rendering, they take no random draws, and they collide with
//! the ground alone (never with the lander, whose island they do not join), so they cannot change
//! the lander's trajectory. Rendering is not ported.
//!
//! Faithfulness: Box2D computes in float32; Gymnasium reads its float32 positions and velocities
//! into Python floats and computes impulses, observations and rewards in float64, and so does this
//! port, operation for operation. Every `np_random.uniform` call (12 terrain heights, the two
//! components of the initial push, and two engine-dispersion values on *every* step, the one
//! `reset` takes included) goes through a [`RandomSource`] in Gymnasium's order: either this
//! crate's ChaCha8 generator (seeded by `reset(Some(seed))`, so seeds do not give Gymnasium's
//! episodes) or a stream of draws recorded from Gymnasium, with which episodes replay
//! Gymnasium's (`tests/lunar_lander_parity.rs`).
//!
//! Parity: replaying Gymnasium's episodes with its recorded draws gives the same observations
//! bit for bit until the lander hits the ground fast enough for Box2D's continuous collision
//! (time of impact) to step in; from there they differ in the last float32 bits (over the
//! fixture: observations by at most ~1e-6, rewards by ~5e-5; terminal steps identical). The one
//! numerically relevant difference between the two engines is `b2Sweep::Advance`: Box2D 2.3.1
//! computes `c0 += beta * (c - c0)`, pybox2d's copy `c0 = (1 - beta) * c0 + beta * c` (same for
//! the angle); with that line patched in the vendored Box2D every fixture episode is bit-exact.
//!
//! pybox2d sets every revolute joint's `referenceAngle` to `bodyB.angle - bodyA.angle` when the
//! definition names both bodies; this port does the same explicitly (without it the legs settle
//! at other angles and the replay of the fixture's first episode fails at step 16).
//!
//! Snapshots: a Box2D world holds contacts, warm-starting impulses and sleep timers that the
//! engine does not expose for restoring, so [`Env::save_state`] saves the running episode as a
//! record instead: the generator's state before its reset built the world, and every control
//! since. [`Env::load_state`] replays the record, which rebuilds the world step for step as it
//! was (the same build of Box2D is deterministic). With draws recorded from Gymnasium there is
//! no generator to save: `save_state` is `null` and `load_state` an error.
//!
//! Threads: the environment is `Send` (it owns its Box2D world exclusively). Box2D 2.3.1 keeps a
//! few global profiling counters (`b2_gjkCalls`, `b2_toiCalls`, ...) and a lazily initialised
//! table of contact constructors, so stepping two worlds *at the same time* on different threads
//! races on those globals; they never feed back into the physics.

use crate::{Action, Env, EnvError, Space, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use wrapped2d::b2;
use wrapped2d::dynamics::world::callbacks::ContactAccess;
use wrapped2d::user_data::{UserData, UserDataTypes};

const FPS: f64 = 50.0;
const SCALE: f64 = 30.0;
const MAIN_ENGINE_POWER: f64 = 13.0;
const SIDE_ENGINE_POWER: f64 = 0.6;
const INITIAL_RANDOM: f64 = 1000.0;
const LANDER_POLY: [(f64, f64); 6] = [
    (-14.0, 17.0),
    (-17.0, 0.0),
    (-17.0, -10.0),
    (17.0, -10.0),
    (17.0, 0.0),
    (14.0, 17.0),
];
const LEG_AWAY: f64 = 20.0;
const LEG_DOWN: f64 = 18.0;
const LEG_W: f64 = 2.0;
const LEG_H: f64 = 8.0;
const LEG_SPRING_TORQUE: f64 = 40.0;
const SIDE_ENGINE_HEIGHT: f64 = 14.0;
const SIDE_ENGINE_AWAY: f64 = 12.0;
const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
const VIEWPORT_W: f64 = 600.0;
const VIEWPORT_H: f64 = 400.0;
const GRAVITY: f64 = -10.0;
const CHUNKS: usize = 11;

/// Where the environment's random draws come from; every `np_random.uniform(low, high)` of
/// Gymnasium is one [`RandomSource::uniform`] call, in the same order.
#[derive(Debug, Clone)]
// One per environment, read on every step: the generator stays inline rather than boxed.
#[allow(clippy::large_enum_variant)]
pub enum RandomSource {
    /// This crate's generator: `low + (high - low) * U[0, 1)` from ChaCha8. `reset(Some(seed))`
    /// replaces it with `ChaCha8Rng::seed_from_u64(seed)`.
    Rng(ChaCha8Rng),
    /// Values recorded from Gymnasium's `np_random.uniform` (already scaled to `[low, high)`),
    /// consumed front to back. `reset(Some(seed))` leaves the stream as it is.
    Recorded(VecDeque<f64>),
}

impl RandomSource {
    /// One draw from `[low, high)`, or `None` when a recorded stream is exhausted.
    pub fn uniform(&mut self, low: f64, high: f64) -> Option<f64> {
        match self {
            RandomSource::Rng(rng) => Some(low + (high - low) * rng.random::<f64>()),
            RandomSource::Recorded(values) => values.pop_front(),
        }
    }
}

/// What each body is, stored as its Box2D user data; `contact` is Gymnasium's `game_over` for
/// the lander and `ground_contact` for a leg, set by the contact listener.
#[derive(Debug, Clone, Copy, Default)]
struct Tag {
    kind: Kind,
    contact: bool,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
enum Kind {
    #[default]
    Moon,
    Lander,
    Leg,
}

struct Tags;

impl UserDataTypes for Tags {
    type BodyData = Tag;
    type JointData = ();
    type FixtureData = ();
}

/// Gymnasium's `ContactDetector`.
struct ContactDetector;

impl b2::ContactListener<Tags> for ContactDetector {
    fn begin_contact(&mut self, mut c: ContactAccess<Tags>) {
        for body in [&mut c.body_a, &mut c.body_b] {
            let tag = body.user_data_mut();
            // The lander touching anything is game over; a leg touching sets ground_contact.
            if matches!(tag.kind, Kind::Lander | Kind::Leg) {
                tag.contact = true;
            }
        }
    }

    fn end_contact(&mut self, mut c: ContactAccess<Tags>) {
        for body in [&mut c.body_a, &mut c.body_b] {
            let tag = body.user_data_mut();
            if tag.kind == Kind::Leg {
                tag.contact = false;
            }
        }
    }
}

/// One episode's world.
struct Sim {
    world: b2::World<Tags>,
    lander: b2::BodyHandle,
    legs: [b2::BodyHandle; 2],
    helipad_y: f64,
    prev_shaping: Option<f64>,
}

// SAFETY: `b2::World` is not `Send` only because it holds raw pointers to the C++ world. The
// world, its bodies and its listener are owned by this `Sim` alone (no handle or pointer leaves
// it), Box2D keeps no per-thread state, and moving the owner to another thread moves all of it.
// (The global profiling counters Box2D increments are noted in the module documentation.)
unsafe impl Send for Sim {}

fn v2(x: f64, y: f64) -> b2::Vec2 {
    b2::Vec2 {
        x: x as f32,
        y: y as f32,
    }
}

/// Gymnasium's `LunarLander` (without its time limit; [`crate::make`] adds the 1000 steps).
pub struct LunarLander {
    continuous: bool,
    random: RandomSource,
    sim: Option<Sim>,
    obs_space: Space,
    act_space: Space,
    /// The running episode, replayable (none with recorded draws or before the first reset).
    record: Option<EpisodeRecord>,
}

/// An episode as [`Env::save_state`] saves it: the generator before the reset, the controls of
/// every step since.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct EpisodeRecord {
    start: ChaCha8Rng,
    controls: Vec<Control>,
}

impl LunarLander {
    /// The discrete environment, `LunarLander-v3`.
    pub fn discrete() -> Self {
        Self::new(false)
    }

    /// The continuous environment, `LunarLanderContinuous-v3`
    /// (`gym.make("LunarLander-v3", continuous=True)`).
    pub fn continuous() -> Self {
        Self::new(true)
    }

    /// A fresh environment with discrete or continuous actions; call [`Env::reset`] first.
    pub fn new(continuous: bool) -> Self {
        let two_pi = 2.0 * std::f64::consts::PI;
        let high: Vec<f32> = [2.5, 2.5, 10.0, 10.0, two_pi, 10.0, 1.0, 1.0]
            .iter()
            .map(|&v| v as f32)
            .collect();
        let low: Vec<f32> = [-2.5, -2.5, -10.0, -10.0, -two_pi, -10.0, -0.0, -0.0]
            .iter()
            .map(|&v| v as f32)
            .collect();
        let act_space = if continuous {
            Space::Box {
                low: vec![-1.0; 2],
                high: vec![1.0; 2],
            }
        } else {
            Space::Discrete { n: 4 }
        };
        Self {
            continuous,
            random: RandomSource::Rng(ChaCha8Rng::seed_from_u64(0)),
            sim: None,
            obs_space: Space::Box { low, high },
            act_space,
            record: None,
        }
    }

    /// Whether actions are continuous.
    pub fn is_continuous(&self) -> bool {
        self.continuous
    }

    /// Replaces the source of random draws, e.g. with draws recorded from Gymnasium (the next
    /// [`Env::reset`] takes its first 14 values, every step two more).
    pub fn set_random_source(&mut self, source: RandomSource) {
        self.random = source;
        self.record = None;
    }

    /// The current source of random draws.
    pub fn random_source(&self) -> &RandomSource {
        &self.random
    }

    /// `not lander.awake`: the lander has come to rest (Box2D put it to sleep).
    pub fn lander_at_rest(&self) -> Option<bool> {
        let sim = self.sim.as_ref()?;
        Some(!sim.world.body(sim.lander).is_awake())
    }

    fn draw(&mut self, low: f64, high: f64) -> Result<f64, EnvError> {
        self.random.uniform(low, high).ok_or_else(|| {
            EnvError::BadState(
                "LunarLander: the recorded random draws are exhausted (Gymnasium took more)".into(),
            )
        })
    }

    /// Builds the world as Gymnasium's `reset` (after seeding); returns the new world.
    fn build(&mut self) -> Result<Sim, EnvError> {
        let mut world = b2::World::<Tags>::new(&v2(0.0, GRAVITY));
        world.set_contact_listener(Box::new(ContactDetector));
        let (chunk_x, smooth_y, helipad_y) = self.terrain()?;
        create_moon(&mut world, &chunk_x, &smooth_y);
        let initial_y = VIEWPORT_H / SCALE;
        let initial_x = VIEWPORT_W / SCALE / 2.0;
        let lander = create_lander(&mut world, initial_x, initial_y);
        let fx = self.draw(-INITIAL_RANDOM, INITIAL_RANDOM)?;
        let fy = self.draw(-INITIAL_RANDOM, INITIAL_RANDOM)?;
        world
            .body_mut(lander)
            .apply_force_to_center(&v2(fx, fy), true);
        let legs = [-1.0f64, 1.0].map(|i| create_leg(&mut world, lander, i, initial_x, initial_y));
        Ok(Sim {
            world,
            lander,
            legs,
            helipad_y,
            prev_shaping: None,
        })
    }

    /// The terrain: `np_random.uniform(0, H / 2, size=(CHUNKS + 1,))` heights, flattened under
    /// the helipad and smoothed; returns the chunks' x, their smoothed y and the helipad's y.
    fn terrain(&mut self) -> Result<(Vec<f64>, Vec<f64>, f64), EnvError> {
        let w = VIEWPORT_W / SCALE;
        let h = VIEWPORT_H / SCALE;
        let mut height = [0.0f64; CHUNKS + 1];
        for v in &mut height {
            *v = self.draw(0.0, h / 2.0)?;
        }
        let chunk_x: Vec<f64> = (0..CHUNKS)
            .map(|i| w / (CHUNKS - 1) as f64 * i as f64)
            .collect();
        let helipad_y = h / 4.0;
        for v in &mut height[CHUNKS / 2 - 2..=CHUNKS / 2 + 2] {
            *v = helipad_y;
        }
        // height[i - 1] at i = 0 is Python's height[-1], the last element.
        let smooth_y: Vec<f64> = (0..CHUNKS)
            .map(|i| {
                let prev = height[(i + CHUNKS) % (CHUNKS + 1)];
                0.33 * (prev + height[i] + height[i + 1])
            })
            .collect();
        Ok((chunk_x, smooth_y, helipad_y))
    }

    /// Gymnasium's `step` on an already validated action: `(main, lateral)` throttles for the
    /// continuous version, or the discrete action.
    fn advance(&mut self, action: Control) -> Result<Step, EnvError> {
        if self.sim.is_none() {
            return Err(EnvError::NotReset);
        }
        // Random draws first (the dispersion is drawn on every step, firing or not).
        let d0 = self.draw(-1.0, 1.0)? / SCALE;
        let d1 = self.draw(-1.0, 1.0)? / SCALE;
        let dispersion = [d0, d1];
        let sim = self.sim.as_mut().expect("checked above");

        let powers = fire_engines(sim, action, dispersion);
        sim.world.step((1.0 / FPS) as f32, 6 * 30, 2 * 30);
        let (state, game_over, awake) = observe(sim);
        let (reward, terminated) = step_reward(sim, &state, powers, game_over, awake);
        Ok(Step {
            obs: state.iter().map(|&v| v as f32).collect(),
            reward,
            terminated,
            truncated: false,
        })
    }
}

/// A validated action, as Gymnasium sees it after `np.clip(action, -1, 1).astype(np.float64)`.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
enum Control {
    Discrete(usize),
    Continuous(f64, f64),
}

impl Env for LunarLander {
    fn id(&self) -> &str {
        if self.continuous {
            "LunarLanderContinuous-v3"
        } else {
            "LunarLander-v3"
        }
    }
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }
    fn action_space(&self) -> &Space {
        &self.act_space
    }

    /// Gymnasium's `reset`: a new world, new terrain, a random push, then one no-op step whose
    /// observation is returned.
    ///
    /// # Panics
    ///
    /// If the random source is a recorded stream with fewer draws than the reset needs (16).
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let (Some(seed), RandomSource::Rng(_)) = (seed, &self.random) {
            self.random = RandomSource::Rng(ChaCha8Rng::seed_from_u64(seed));
        }
        self.record = match &self.random {
            RandomSource::Rng(rng) => Some(EpisodeRecord {
                start: rng.clone(),
                controls: Vec::new(),
            }),
            RandomSource::Recorded(_) => None,
        };
        self.build_episode()
    }

    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError> {
        self.act_space.check(&action)?;
        let control = match action {
            Action::Discrete(a) => Control::Discrete(a),
            // In range after the check, so Gymnasium's np.clip(action, -1, +1) is the identity.
            Action::Continuous(a) => Control::Continuous(f64::from(a[0]), f64::from(a[1])),
        };
        let step = self.advance(control)?;
        if let Some(r) = self.record.as_mut() {
            r.controls.push(control);
        }
        Ok(step)
    }

    /// The running episode's record (`null` with recorded draws, or before the first reset).
    fn save_state(&self) -> serde_json::Value {
        match (&self.record, &self.sim) {
            (Some(r), Some(_)) => serde_json::to_value(r).unwrap_or(serde_json::Value::Null),
            _ => serde_json::Value::Null,
        }
    }

    /// Replays a record of [`Env::save_state`]: the world is rebuilt step for step.
    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), EnvError> {
        let bad = |why: String| EnvError::BadState(format!("{}: {why}", self.id()));
        if state.is_null() {
            return Err(bad(
                "no saved episode (the state of a run on recorded draws cannot be saved)".into(),
            ));
        }
        let record: EpisodeRecord =
            serde_json::from_value(state.clone()).map_err(|e| bad(e.to_string()))?;
        if let Some(c) = record.controls.iter().find(|c| !self.control_fits(c)) {
            return Err(bad(format!(
                "saved control {c:?} is not an action of this version"
            )));
        }
        self.random = RandomSource::Rng(record.start.clone());
        self.build_episode();
        for &c in &record.controls {
            self.advance(c)?;
        }
        self.record = Some(record);
        Ok(())
    }
}

impl LunarLander {
    /// A new world from the random source, then the reset's no-op step; its observation.
    ///
    /// # Panics
    ///
    /// If the random source is a recorded stream with fewer draws than the reset needs (16).
    fn build_episode(&mut self) -> Vec<f32> {
        self.sim = None;
        let sim = self
            .build()
            .expect("LunarLander::reset: recorded random draws exhausted");
        self.sim = Some(sim);
        let noop = if self.continuous {
            Control::Continuous(0.0, 0.0)
        } else {
            Control::Discrete(0)
        };
        self.advance(noop)
            .expect("LunarLander::reset: recorded random draws exhausted")
            .obs
    }

    /// Whether `c` is a valid action of this version (the kind, in range).
    fn control_fits(&self, c: &Control) -> bool {
        match (*c, self.continuous) {
            (Control::Discrete(a), false) => a < 4,
            (Control::Continuous(m, l), true) => [m, l].iter().all(|v| (-1.0..=1.0).contains(v)),
            _ => false,
        }
    }
}

/// The moon: a floor edge and one edge per terrain chunk.
fn create_moon(world: &mut b2::World<Tags>, chunk_x: &[f64], smooth_y: &[f64]) {
    let w = VIEWPORT_W / SCALE;
    let moon = world.create_body_with(
        &b2::BodyDef::new(),
        Tag {
            kind: Kind::Moon,
            contact: false,
        },
    );
    let mut body = world.body_mut(moon);
    let floor = b2::EdgeShape::new_with(&v2(0.0, 0.0), &v2(w, 0.0));
    body.create_fixture(&floor, &mut b2::FixtureDef::new());
    for i in 0..CHUNKS - 1 {
        let edge = b2::EdgeShape::new_with(
            &v2(chunk_x[i], smooth_y[i]),
            &v2(chunk_x[i + 1], smooth_y[i + 1]),
        );
        let mut def = b2::FixtureDef {
            density: 0.0,
            friction: 0.1,
            ..b2::FixtureDef::new()
        };
        body.create_fixture(&edge, &mut def);
    }
}

/// The lander's body at `(x, y)`.
fn create_lander(world: &mut b2::World<Tags>, x: f64, y: f64) -> b2::BodyHandle {
    let lander = world.create_body_with(
        &b2::BodyDef {
            body_type: b2::BodyType::Dynamic,
            position: v2(x, y),
            angle: 0.0,
            ..b2::BodyDef::new()
        },
        Tag {
            kind: Kind::Lander,
            contact: false,
        },
    );
    let verts: Vec<b2::Vec2> = LANDER_POLY
        .iter()
        .map(|&(x, y)| v2(x / SCALE, y / SCALE))
        .collect();
    let shape = b2::PolygonShape::new_with(&verts);
    let mut def = b2::FixtureDef {
        density: 5.0,
        friction: 0.1,
        restitution: 0.0,
        filter: b2::Filter {
            category_bits: 0x0010,
            mask_bits: 0x001,
            group_index: 0,
        },
        ..b2::FixtureDef::new()
    };
    world.body_mut(lander).create_fixture(&shape, &mut def);
    lander
}

/// Leg `i` (-1: left, 1: right) on a motorised revolute joint with limits to the lander at
/// `(x, y)`.
fn create_leg(
    world: &mut b2::World<Tags>,
    lander: b2::BodyHandle,
    i: f64,
    x: f64,
    y: f64,
) -> b2::BodyHandle {
    let leg = world.create_body_with(
        &b2::BodyDef {
            body_type: b2::BodyType::Dynamic,
            position: v2(x - i * LEG_AWAY / SCALE, y),
            angle: (i * 0.05) as f32,
            ..b2::BodyDef::new()
        },
        Tag {
            kind: Kind::Leg,
            contact: false,
        },
    );
    let shape = b2::PolygonShape::new_box((LEG_W / SCALE) as f32, (LEG_H / SCALE) as f32);
    let mut def = b2::FixtureDef {
        density: 1.0,
        restitution: 0.0,
        filter: b2::Filter {
            category_bits: 0x0020,
            mask_bits: 0x001,
            group_index: 0,
        },
        ..b2::FixtureDef::new()
    };
    world.body_mut(leg).create_fixture(&shape, &mut def);
    let (lower, upper) = if i < 0.0 {
        (0.9 - 0.5, 0.9)
    } else {
        (-0.9, -0.9 + 0.5)
    };
    // pybox2d: referenceAngle = bodyB.angle - bodyA.angle (float32 angles, float64
    // difference, stored as float32).
    let reference_angle = {
        let a = f64::from(world.body(lander).angle());
        let b = f64::from(world.body(leg).angle());
        (b - a) as f32
    };
    let mut rjd = b2::RevoluteJointDef::new(lander, leg);
    rjd.local_anchor_a = v2(0.0, 0.0);
    rjd.local_anchor_b = v2(i * LEG_AWAY / SCALE, LEG_DOWN / SCALE);
    rjd.reference_angle = reference_angle;
    rjd.enable_motor = true;
    rjd.enable_limit = true;
    rjd.max_motor_torque = LEG_SPRING_TORQUE as f32;
    rjd.motor_speed = (0.3 * i) as f32;
    rjd.lower_angle = lower as f32;
    rjd.upper_angle = upper as f32;
    world.create_joint(&rjd);
    leg
}

/// Fires the engines `action` asks for on the lander (impulses at the engines' positions, moved
/// by `dispersion`); returns the main and the side engine's power.
fn fire_engines(sim: &mut Sim, action: Control, dispersion: [f64; 2]) -> (f64, f64) {
    let mut lander = sim.world.body_mut(sim.lander);
    let angle = f64::from(lander.angle());
    let tip = (angle.sin(), angle.cos());
    let side = (-tip.1, tip.0);

    let main = match action {
        Control::Continuous(a0, _) if a0 > 0.0 => Some((a0.clamp(0.0, 1.0) + 1.0) * 0.5),
        Control::Discrete(2) => Some(1.0),
        _ => None,
    };
    let mut m_power = 0.0;
    if let Some(p) = main {
        m_power = p;
        let ox =
            tip.0 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * dispersion[0]) + side.0 * dispersion[1];
        let oy = -tip.1 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * dispersion[0])
            - side.1 * dispersion[1];
        let pos = *lander.position();
        let impulse_pos = (f64::from(pos.x) + ox, f64::from(pos.y) + oy);
        lander.apply_linear_impulse(
            &v2(
                -ox * MAIN_ENGINE_POWER * m_power,
                -oy * MAIN_ENGINE_POWER * m_power,
            ),
            &v2(impulse_pos.0, impulse_pos.1),
            true,
        );
    }

    let lateral = match action {
        Control::Continuous(_, a1) if a1.abs() > 0.5 => {
            Some((a1.signum(), a1.abs().clamp(0.5, 1.0)))
        }
        Control::Discrete(a @ (1 | 3)) => Some((a as f64 - 2.0, 1.0)),
        _ => None,
    };
    let mut s_power = 0.0;
    if let Some((direction, p)) = lateral {
        s_power = p;
        let ox = tip.0 * dispersion[0]
            + side.0 * (3.0 * dispersion[1] + direction * SIDE_ENGINE_AWAY / SCALE);
        let oy = -tip.1 * dispersion[0]
            - side.1 * (3.0 * dispersion[1] + direction * SIDE_ENGINE_AWAY / SCALE);
        // Gymnasium uses 17 here where SIDE_ENGINE_HEIGHT (14) seems meant; kept.
        let pos = *lander.position();
        let impulse_pos = (
            f64::from(pos.x) + ox - tip.0 * 17.0 / SCALE,
            f64::from(pos.y) + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE,
        );
        lander.apply_linear_impulse(
            &v2(
                -ox * SIDE_ENGINE_POWER * s_power,
                -oy * SIDE_ENGINE_POWER * s_power,
            ),
            &v2(impulse_pos.0, impulse_pos.1),
            true,
        );
    }
    (m_power, s_power)
}

/// The observation after a step, whether the lander's body touched the ground (game over), and
/// whether it is still awake.
fn observe(sim: &Sim) -> ([f64; 8], bool, bool) {
    let lander = sim.world.body(sim.lander);
    let pos = *lander.position();
    let vel = *lander.linear_velocity();
    let (px, py) = (f64::from(pos.x), f64::from(pos.y));
    let (vx, vy) = (f64::from(vel.x), f64::from(vel.y));
    let contact = |leg: b2::BodyHandle| {
        if sim.world.body(leg).user_data().contact {
            1.0
        } else {
            0.0
        }
    };
    let state = [
        (px - VIEWPORT_W / SCALE / 2.0) / (VIEWPORT_W / SCALE / 2.0),
        (py - (sim.helipad_y + LEG_DOWN / SCALE)) / (VIEWPORT_H / SCALE / 2.0),
        vx * (VIEWPORT_W / SCALE / 2.0) / FPS,
        vy * (VIEWPORT_H / SCALE / 2.0) / FPS,
        f64::from(lander.angle()),
        20.0 * f64::from(lander.angular_velocity()) / FPS,
        contact(sim.legs[0]),
        contact(sim.legs[1]),
    ];
    let game_over = lander.user_data().contact;
    let awake = lander.is_awake();
    (state, game_over, awake)
}

/// Gymnasium's reward: the change in shaping, minus the fuel spent; -100 on a crash or leaving
/// the screen, +100 once the lander rests (falls asleep). Returns it and `terminated`.
fn step_reward(
    sim: &mut Sim,
    state: &[f64; 8],
    powers: (f64, f64),
    game_over: bool,
    awake: bool,
) -> (f64, bool) {
    let (m_power, s_power) = powers;
    let shaping = -100.0 * (state[0] * state[0] + state[1] * state[1]).sqrt()
        - 100.0 * (state[2] * state[2] + state[3] * state[3]).sqrt()
        - 100.0 * state[4].abs()
        + 10.0 * state[6]
        + 10.0 * state[7];
    let mut reward = match sim.prev_shaping {
        Some(prev) => shaping - prev,
        None => 0.0,
    };
    sim.prev_shaping = Some(shaping);
    reward -= m_power * 0.30;
    reward -= s_power * 0.03;

    let mut terminated = false;
    if game_over || state[0].abs() >= 1.0 {
        terminated = true;
        reward = -100.0;
    }
    if !awake {
        terminated = true;
        reward = 100.0;
    }
    (reward, terminated)
}
