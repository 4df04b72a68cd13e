pub mod volume;
pub mod vox;
