//! selftouch: real-time self-contact retargeting of avatars down to finger
//! level (Delahaye, Herbelin & Boulic), extending the egocentric coordinates of
//! Molla, Galvan Debarba & Boulic (2017).
//!
//! The core (`skeleton`, `io`, …) is pure Rust on `glam`: no web, no GPU.
//! Conventions throughout: metres, seconds, radians; right-handed, +Y up;
//! `world_from_joint` names a transform from a joint's frame to the world
//! (model space); `_ws` / `_ls` suffixes mark world- and local-space values.
#![warn(missing_docs)]
// `!(x >= a)` is how this crate rejects NaN together with out-of-range
// values (a NaN fails every comparison); clippy would have `partial_cmp`.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod avatar;
pub mod build;
pub mod calibrate;
pub mod egocentric;
pub mod embed;
pub mod error;
pub mod eval;
pub mod filter;
pub mod generate;
pub mod geometry;
pub mod hid;
pub mod inspect;
pub mod io;
pub mod live;
pub mod metrics;
pub mod remote;
#[cfg(feature = "render")]
pub mod render;
#[cfg(feature = "server")]
pub mod server;
pub mod skeleton;
pub mod solve;
pub mod surface;
pub mod take;
pub mod vmc;
#[cfg(any(feature = "web", test))]
pub mod web;

pub use avatar::Avatar;
pub use error::{Error, ErrorKind, Result, Warning};
pub use skeleton::{HumanBone, HumanoidMap, Pose, Skeleton, Transform};
pub use take::{SourceFormat, Take};

/// Path of the shared conformance data (`../shared/data` beside the
/// repository), used by tests and examples; `None` when that folder is absent.
pub fn shared_data_dir() -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    p.is_dir().then_some(p)
}
