//! The transport layer: the discrete-radiosity solve, Jacobi iterations by sweeping 3D
//! discrete lines.
//!
//! One bounce gathers, for every voxel side, the light arriving along every direction of
//! the discrete sphere:
//!
//! ```text
//!   H(x) = sum_sigma B(V(x, sigma)) cos(theta_x) A(sigma) / pi / S(n_x),    B' = E + rho H
//! ```
//!
//! where `V(x, sigma)` is the first voxel met from `x` along the discrete line of direction
//! `sigma` and `S(n)` the cosine-weighted hemisphere sum of the direction factors (1 up to
//! the sphere's discretisation; dividing by it makes a closed white room conserve energy
//! exactly).
//!
//! One pass gathers over every direction; the fast pass (the `sweep` module) walks every
//! direction pair's lines slice by slice with a last-voxel-on-line table: nothing stored
//! or sorted per direction, memory O(N) plus one slice-sized table.
//!
//! Visibility rules (shared with the [`reference`](mod@reference) solver):
//! * a voxel never occludes itself: a line passes through the run of voxels it lies in,
//!   consecutive voxels of the line that are linked: of one plane
//!   (a grazing line over a flat floor crosses several floor voxels), or neighbours on
//!   one curved smooth surface whose normals agree (a mesh's triangles are each a plane);
//! * the seen voxel passes on the radiosity of the side facing the receiver; a one-sided
//!   voxel seen from behind is black but still blocks;
//! * a side receives only from its own half-space.

pub(crate) mod balance;
pub mod checkpoint;
pub(crate) mod curved;
pub(crate) mod direct_light;
pub mod groups;
pub mod hooks;
pub(crate) mod iterate;
pub mod memory;
pub mod options;
pub(crate) mod prepared;
pub mod progress;
pub mod reference;
pub(crate) mod relit;
pub(crate) mod rim;
pub(crate) mod shown;
pub(crate) mod silhouette;
pub mod solution;
pub mod solve;
pub mod state;
pub mod sums;
pub(crate) mod sun;
pub(crate) mod sweep;

pub use groups::GroupSolution;
pub use hooks::{SolveHooks, WorkShare};
pub use memory::{
    BYTES_PER_TRIANGLE, SolveFootprint, estimated_solve_bytes, later_directions_bytes,
    light_group_bytes,
};
pub use options::{DEFAULT_SHADOW_RAYS, Scheme, SolveOptions};
pub use progress::{NoProgress, Progress};
pub use reference::solve_reference;
pub use solution::{PowerBalance, Remainder, Solution};
pub use solve::{solve, solve_with};
pub use state::{Balance, SolverState};
pub use sums::PassSums;
