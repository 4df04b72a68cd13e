pub mod bvh;
pub mod directions;
pub mod lines;
pub mod order;
