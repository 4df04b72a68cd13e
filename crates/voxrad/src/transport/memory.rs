//! The memory a solve will need, estimated before anything big is allocated.

/// Memory a solve holds per scene triangle for exact shadow rays, bytes: the voxel scene's
/// copy of the triangles, their copy in grid units, the hierarchy over them and its
/// build's boxes and centroids.
pub const BYTES_PER_TRIANGLE: u64 = 400;

/// An estimate of the peak memory, in bytes, of solving a scene of `voxels` voxels on a
/// grid of `dims` with at least `directions` directions on `threads` worker threads, the
/// voxel scene itself included: what a run needs beyond the program's own few megabytes.
///
/// Per voxel (two sides): the voxel scene (about 60 bytes), the solver's per-voxel data
/// (93, the direct scheme's irradiance included), the sweep's records, sums and geometry (112) and slice orders (12), and for a
/// bounce B, H, the escape weights, the scales, the pass's sums and, with `--conserve`,
/// a scaled copy of B (136). One line table
/// of 28 bytes a line for the direction with the most lines (at most
/// `(n_e + n_d)(n_f + n_d)` for dominant axis `d`). With `--conserve`, each worker thread
/// also holds its share of a scatter pass's sums (48 per voxel) and its own line table;
/// they are counted whatever the options, so this is an upper bound for plain solves. The
/// direct scheme adds one bit per grid cell while it shoots its shadow rays, and for scenes
/// of triangles [`BYTES_PER_TRIANGLE`] a triangle, which the caller adds
/// (this knows no triangle count). The
/// voxeliser's own peak is below the solver's. Keep this in step with the solver's data
/// structures (the `voxrad-cli` tests hold it to a factor 2 of the measured peak).
pub fn estimated_solve_bytes(voxels: u64, dims: [u32; 3], directions: u32, threads: usize) -> u64 {
    let scene = std::mem::size_of::<crate::voxels::model::Voxel>() as u64 + 16;
    // pos, normal, plane, smooth, two_sided, surface, proxy, coverage, side_height,
    // inv_hemisphere, edge, area, and the direct scheme's irradiance.
    let prepared = 12 + 12 + 4 + 4 + 1 + 8 + 4 + 4 + 8 + 4 + 4 + 8 + 24;
    let sweep = crate::transport::sweep::BYTES_PER_VOXEL as u64;
    let orders = 12;
    // B, H, escape weights, row and col, a gather's sums (acc, escape, dark), and with
    // `conserve` the scaled copy of B the gather reads.
    let bounce = 24 + 24 + 8 + 16 + (24 + 8 + 8) + 24;
    let per_voxel = scene + prepared + sweep + orders + bounce;
    let scatter_sums = 2 * (12 + 4 + 4 + 4);
    let pairs =
        crate::geom::directions::sphere_count(crate::geom::directions::radius_for(directions)) / 2;
    let workers = (threads.max(1) as u64).min(pairs.max(1));
    let [x, y, z] = dims.map(u64::from);
    let lines = [(y, z, x), (x, z, y), (x, y, z)]
        .iter()
        .map(|&(e, f, d)| (e + d) * (f + d))
        .max()
        .unwrap_or(0);
    let direction_bytes = pairs * std::mem::size_of::<crate::geom::directions::Direction>() as u64;
    // The direct scheme's occupancy bits, one a cell, while the shadow rays are shot.
    let occupancy = x * y * z / 8;
    voxels
        .saturating_mul(per_voxel + workers * scatter_sums)
        .saturating_add(
            (workers + 1).saturating_mul(lines * crate::transport::sweep::BYTES_PER_LINE as u64),
        )
        .saturating_add(direction_bytes)
        .saturating_add(occupancy)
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
