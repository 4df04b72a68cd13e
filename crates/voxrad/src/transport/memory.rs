//! The memory a solve will need, estimated before anything big is allocated.
//!
//! The estimate follows the solver's data structures, array by array, at the solve's
//! peak: the end of its first gather, when the sweep, the gathered light and the escape
//! and dark weights that gather measured are all alive. Keep it in step with them: the
//! `voxrad-cli` tests hold it to 15 % of the measured peak, and docs/performance.md
//! (Memory) lists the measurements it was checked against.

use crate::geom::directions::{Direction, radius_for, sphere_count};
use crate::transport::sweep::{BLOCK_ROWS, BYTES_PER_LINE, BYTES_PER_VOXEL};
use crate::voxels::model::Voxel;

/// Memory a solve holds per scene triangle for exact shadow rays, bytes: the scene's
/// triangles and the voxel scene's copy of them, their copy in grid units, the hierarchy
/// over them and its build's boxes and centroids. Without shadow rays only
/// [`HELD_TRIANGLE_BYTES`].
pub const BYTES_PER_TRIANGLE: u64 = 400;

/// One cell of a voxel solid's label grid, bytes.
const LABEL_BYTES: u64 = std::mem::size_of::<u16>() as u64;

/// Memory held per scene triangle without shadow rays, bytes: the scene's triangle, its
/// mesh part's index and texture coordinates, and the voxel scene's copy.
const HELD_TRIANGLE_BYTES: u64 =
    2 * std::mem::size_of::<crate::geom::triangle::Triangle>() as u64 + 4 + 24;

/// The program's own resident memory before it holds any scene: code, libraries, the
/// worker threads' stacks (measured about 6.7 MB for the CLI).
const PROGRAM_BYTES: u64 = 6 << 20;

/// What a solve's memory depends on beside its voxel count and grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolveFootprint {
    /// At least this many sphere directions (the line tables follow the set's pairs).
    pub directions: u32,
    /// Worker threads: `conserve`'s scatter passes keep sums and a line table per worker.
    pub threads: usize,
    /// Balancing (`--conserve`): the scales and the scatter passes' sums.
    pub conserve: bool,
    /// The direct scheme with emitters to sample: each side's exact direct light, and
    /// the shadow rays' hierarchy over the triangles.
    pub direct: bool,
    /// The scene's triangles (none for voxel solids).
    pub triangles: u64,
    /// The cells of the scene's voxel solids: their label grids, which the scene holds
    /// through the solve.
    pub solid_cells: u64,
    /// The scene has a sky: its light per side, measured once.
    pub sky: bool,
    /// The scene has a sun: its irradiance per side.
    pub sun: bool,
    /// `--remainder`: the irradiance of the last two bounces is kept.
    pub remainder: bool,
}

/// An estimate of the peak memory, in bytes, of solving a scene of `voxels` voxels on a
/// grid of `dims` as `footprint` says, the voxel scene and the program's own few
/// megabytes included.
///
/// Per voxel (two sides, bytes): the voxel scene (its voxels and five arrays, 64), the
/// solver's own per-voxel data (areas, edges and hemisphere sums, 18), B (24), the
/// sweep's records, links, flags and gathered light (78), the slice order the records are
/// laid out from (4, made for each axis in turn), and what the first gather measures (the
/// escape and dark weights, 16, handed over as they were gathered).
/// Options add per voxel: the direct light (24), the sky's light (24), the sun's
/// irradiance (24), the last bounce's H for `remainder` (24), and for `conserve` the sender
/// scales and what a balancing gather sends (32), a scatter pass's total sums (48) and
/// the three slice orders its workers walk (12),
/// plus per worker its share of them (48) and a line table of the grid's whole
/// cross-section. Each worker's gather table holds
/// one block of lines. Light groups and a later direction set add
/// [`light_group_bytes`] and [`later_directions_bytes`], which the caller adds. Voxel
/// solids add their label grids (2 bytes a cell); triangles what the scene and the voxel
/// scene hold of them, and for shadow rays [`BYTES_PER_TRIANGLE`] in all a triangle.
pub fn estimated_solve_bytes(voxels: u64, dims: [u32; 3], footprint: &SolveFootprint) -> u64 {
    let scene = std::mem::size_of::<Voxel>() as u64 + 5 * 4;
    // two_sided, inv_hemisphere, curved, edge, area (the rest is the scene's).
    let prepared = 1 + 4 + 1 + 4 + 8;
    let iterate = 24;
    let sweep = BYTES_PER_VOXEL as u64;
    let orders = 4;
    let first_gather = 16;
    let mut per_voxel = scene + prepared + iterate + sweep + orders + first_gather;
    let option = |on: bool, bytes: u64| if on { bytes } else { 0 };
    per_voxel += option(footprint.direct, 24)
        + option(footprint.sky, 24)
        + option(footprint.sun, 24)
        + option(footprint.remainder, 24)
        + option(footprint.conserve, 32 + 48 + 12);
    let pairs = sphere_count(radius_for(footprint.directions)) / 2;
    let workers = (footprint.threads.max(1) as u64).min(pairs.max(1));
    let [x, y, z] = dims.map(u64::from);
    // Lines of the widest direction, and a block's rows of them: at most
    // `(n_e + n_d)(n_f + n_d)` and `n_f + n_d` a row for dominant axis `d`.
    let frames = [(y, z, x), (x, z, y), (x, y, z)];
    let lines = frames.iter().map(|&(e, f, d)| (e + d) * (f + d)).max();
    let row = frames.iter().map(|&(_, f, d)| f + d).max();
    let line = BYTES_PER_LINE as u64;
    let gather_tables = workers * BLOCK_ROWS as u64 * row.unwrap_or(0) * line;
    let scatter = match footprint.conserve {
        true => workers.saturating_mul(
            voxels
                .saturating_mul(48)
                .saturating_add(lines.unwrap_or(0) * line),
        ),
        false => 0,
    };
    let direction_bytes = pairs * std::mem::size_of::<Direction>() as u64;
    // The direct scheme's occupancy bits, one a cell, while the shadow rays are shot.
    let occupancy = option(footprint.direct, x * y * z / 8);
    let triangles = footprint.triangles.saturating_mul(match footprint.direct {
        true => BYTES_PER_TRIANGLE,
        false => HELD_TRIANGLE_BYTES,
    });
    voxels
        .saturating_mul(per_voxel)
        .saturating_add(scatter)
        .saturating_add(gather_tables)
        .saturating_add(direction_bytes)
        .saturating_add(occupancy)
        .saturating_add(triangles)
        .saturating_add(footprint.solid_cells.saturating_mul(LABEL_BYTES))
        .saturating_add(PROGRAM_BYTES)
}

/// The memory that a coarser sphere for the later bounces (`--later-directions`) adds to
/// [`estimated_solve_bytes`] for `voxels` voxels of `groups` light groups: per voxel and
/// group, the last bounce's change of H, the irradiance before the bounce, held while
/// the change is added, and what the change makes the sides send (24 bytes each). The
/// later sphere's sweep replaces the full one's, and its line table is no larger.
pub fn later_directions_bytes(voxels: u64, groups: usize) -> u64 {
    voxels.saturating_mul(3 * 24 * groups.max(1) as u64)
}

/// The memory that keeping `groups` light groups apart adds to
/// [`estimated_solve_bytes`] for `voxels` voxels (none with one group). Per voxel and
/// group: the direct light, B and H, a gather's sums and the values it sends, the sweep's
/// sent and gathered light (24 bytes each), and the solution's four arrays of each
/// group's share (96).
pub fn light_group_bytes(voxels: u64, groups: usize) -> u64 {
    if groups <= 1 {
        return 0;
    }
    let per_group = 7 * 24 + 96;
    voxels.saturating_mul(per_group * groups as u64)
}
