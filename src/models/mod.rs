//! Models written in Rust, generic over the scalar. Model files (`models/*.toml`) are the other
//! way in; see [`crate::model_file`].

pub mod x4_flyer;
