pub mod checkpoint;
pub mod direct_light;
pub mod reference;
pub mod solver;
pub(crate) mod sweep;
