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
//! Visibility rules (shared with the [`reference`](crate::transport::reference) solver):
//! * a voxel never occludes itself: a line passes through the run of voxels it lies in,
//!   consecutive voxels of the line that are [`linked`](Prepared::linked): of one plane
//!   (a grazing line over a flat floor crosses several floor voxels), or neighbours on
//!   one curved smooth surface whose normals agree (a mesh's triangles are each a plane);
//! * the seen voxel passes on the radiosity of the side facing the receiver; a one-sided
//!   voxel seen from behind is black but still blocks;
//! * a side receives only from its own half-space.

pub mod balance;
pub mod checkpoint;
pub mod direct_light;
pub mod hooks;
pub mod iterate;
pub mod memory;
pub mod options;
pub mod prepared;
pub mod progress;
pub mod reference;
pub mod shown;
pub mod silhouette;
pub mod solution;
pub mod solve;
pub mod state;
pub mod sums;
pub mod sun;
pub(crate) mod sweep;
