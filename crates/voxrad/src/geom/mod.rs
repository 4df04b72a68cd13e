//! The geometry layer: the discrete geometry the method stands on (the discrete sphere
//! of directions, the partition of space into 3D naive discrete lines, the slice orders
//! that walk them without sorting) and the continuous one it is fed (triangles, the voxel
//! grid, a bounding volume hierarchy for exact rays).

pub mod bvh;
pub mod directions;
pub mod grid;
pub mod lines;
pub mod order;
pub mod triangle;

pub use directions::{Direction, DirectionSet};
pub use grid::Grid;
pub use triangle::Triangle;
