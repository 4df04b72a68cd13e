//! The largest values voxrad accepts, in one place: every reader, flag and setting is
//! checked against these before anything is allocated from it.

/// Largest accepted resolution: voxels along the longest side of the scene bounds. It
/// bounds the voxel grid's memory, and keeps every grid coordinate within 16 bits.
pub const MAX_RESOLUTION: u32 = 4096;
/// Largest accepted direction count (a sphere of radius about 282); beyond it the factor
/// integration and the solve are far outside any useful budget.
pub const MAX_DIRECTIONS: u32 = 1_000_000;
/// Largest accepted bounce count.
pub const MAX_BOUNCES: u32 = 100_000;
/// Largest accepted image width and height, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Largest accepted magnitude of a coordinate; keeps products and squares finite.
pub const MAX_COORDINATE: f64 = 1e12;
/// Smallest voxel size of a `vox` or `volume` object, relative to the larger of 1 and its
/// translation's largest component: finer voxels would vanish into the coordinates'
/// rounding.
pub const MIN_VOXEL_SIZE: f64 = 1e-9;
/// Most cells a solid may hold (2 GiB of labels): loaders and resampling refuse more
/// before allocating.
pub const MAX_CELLS: u64 = 1 << 30;
/// Most shadow rays a voxel side may shoot towards small emitters (`--shadow-rays`).
pub const MAX_SHADOW_RAYS: u32 = 65_536;
/// Most samples an image may take per pixel (`--samples`).
pub const MAX_PIXEL_SAMPLES: u32 = 256;
/// Smallest and largest accepted lightmap side, in texels (`--lightmap-size`): below 16
/// a dilated island is mostly gutter; 8192 is the largest texture engines commonly load.
pub const MIN_LIGHTMAP_SIZE: u32 = 16;
/// See [`MIN_LIGHTMAP_SIZE`].
pub const MAX_LIGHTMAP_SIZE: u32 = 8192;
