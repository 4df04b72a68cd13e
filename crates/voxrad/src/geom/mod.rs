pub mod bvh;
pub mod directions;
pub mod grid;
pub mod lines;
pub mod order;
pub mod triangle;
