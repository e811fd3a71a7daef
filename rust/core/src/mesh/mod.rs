//! Collision meshes of a hand: the files a URDF's `<mesh>` elements name, read
//! ([`formats`]), reduced to convex pieces ([`convex`]) and cached by content ([`loader`]).

pub mod convex;
pub mod formats;
pub mod loader;

pub use convex::ConvexPiece;
pub use loader::{MeshOptions, MeshUse};
