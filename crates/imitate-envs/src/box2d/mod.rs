//! Gymnasium's Box2D environments, on Box2D 2.3.1 (the C++ engine, through the `wrapped2d`
//! crate; building it needs CMake and a C++ compiler).

mod lunar_lander;

pub use lunar_lander::{LunarLander, RandomSource};
