pub mod solid_surface;
pub mod voxelize;
