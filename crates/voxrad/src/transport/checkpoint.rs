//! Checkpoints: the solver's state saved between bounces, so that a long solve can be
//! stopped and resumed, bit for bit, where it was.
//!
//! A checkpoint is a small binary file, all numbers little-endian (version 6):
//!
//! ```text
//! magic        8 bytes  "VOXRADCK"
//! version      u32      6
//! fingerprint  u64      hash of the voxel scene, the direction sphere, `conserve`, the
//!                       scheme, the light groups
//! voxels       u64      voxel count of the scene (sides = 2 x voxels)
//! directions   u32      sphere directions used
//! conserve     u8       0 or 1
//! balanced     u8       1 when the balancing scales follow (conserve), else 0
//! bounces      u32      bounces done
//! groups       u32      light groups kept apart (1 without `--light-groups`)
//! radiosity    sides x groups x 3 x f32
//! irradiance   sides x groups x 3 x f32
//! escape       sides x f32
//! row, col     sides x f32 each, only when balanced
//! sky          sides x 3 x f32, only once a gather has measured the sky
//! direct       sides x groups x 3 x f32, only with several groups: the direct light
//! step         sides x groups x 3 x f32, only with later directions from bounce 2 on:
//!              the last bounce's change of the irradiance
//! flux         (bounces + 1) x 3 x f64, then with several groups (bounces + 1) x
//!              groups x 3 x f64
//! checksum     u64      FNV-1a of every byte before it
//! ```
//!
//! [`read`] checks the header against the scene being resumed before it allocates
//! anything, and every array length against the scene's voxel count, so a truncated,
//! foreign or garbage file is refused with an input error rather than trusted.

use std::io::{BufReader, Read, Write};
use std::path::Path;

use crate::geom::directions::{radius_for, sphere_count};
use crate::transport::options::SolveOptions;
use crate::transport::state::{Balance, SolverState};
use crate::voxels::model::VoxelScene;
use crate::{Error, Result};

const MAGIC: &[u8; 8] = b"VOXRADCK";
/// 2: the fingerprint covers the directions scheme. 3: lines pass through curved smooth
/// surfaces, and the fingerprint covers each voxel's one. 4: lines see past the part of a
/// convex edge voxel they do not meet. 5: the last gather's sky is kept. 6: lines pass
/// free rims and a curved mesh's proud voxels, and the fingerprint covers the rims.
/// Older checkpoints are refused.
const VERSION: u32 = 6;
/// Bytes before the arrays: magic, version, fingerprint, voxels, directions, four flags
/// (conserve, balanced, sky measured, direct light kept), bounces, light groups.
const HEADER_BYTES: u64 = 8 + 4 + 8 + 8 + 4 + 4 + 4 + 4;

/// What a checkpoint must match to be resumed: the voxel scene and the solve options
/// other than the bounce count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fingerprint {
    /// Hash of everything the solver reads from the scene, the sphere and `conserve`.
    pub hash: u64,
    /// Voxels of the scene.
    pub voxels: u64,
    /// Sphere directions the solve uses (the sphere for `options.directions`).
    pub directions: u32,
    /// Whether the solve conserves energy exactly.
    pub conserve: bool,
    /// The light groups the solve keeps apart (1 without `--light-groups`).
    pub groups: u32,
}

/// The fingerprint of solving `scene` with `options` (whatever the bounce count).
///
/// It hashes every voxel's position, normal, plane, smooth surface, materials (their values, not only
/// their indices), areas, and what the voxeliser derived for it (proxy, coverage, plane
/// heights, edge surfaces), the grid, the direction sphere (and the later bounces' one),
/// `conserve` and the directions scheme (with the direct scheme, its shadow-ray count and
/// the scene's triangles, which its rays test): two runs with the same fingerprint compute the same bounces.
pub fn fingerprint(scene: &VoxelScene, options: &SolveOptions) -> Fingerprint {
    let radius = radius_for(options.directions);
    let directions = u32::try_from(sphere_count(radius)).unwrap_or(u32::MAX);
    let mut h = Fnv::new();
    h.u32(radius);
    h.u32(directions);
    h.bytes(&[options.conserve as u8, options.scheme as u8]);
    let groups = match options.light_groups {
        true => scene
            .light_groups()
            .map(|g| g.names().to_vec())
            .unwrap_or_default(),
        false => Vec::new(),
    };
    h.u64(groups.len() as u64);
    for name in &groups {
        h.bytes(name.as_bytes());
        h.bytes(&[0]);
    }
    if options.light_groups {
        // Which material's light is in which group.
        for m in 0..scene.materials().len() as u32 {
            let g = scene.light_groups().and_then(|g| g.of_material(m));
            h.u32(g.map_or(u32::MAX, |g| g as u32));
        }
    }
    if let Some(reach) = options.ao_reach {
        h.f64(reach);
    }
    if let Some(later) = options.later_set() {
        // Hashed only when used, so that checkpoints of runs without it stay valid.
        h.bytes(b"later");
        h.u32(later.radius);
    }
    if options.scheme == crate::transport::options::Scheme::Direct {
        // Exact shadow rays see the triangles themselves, finer than the voxels.
        h.u32(options.shadow_rays);
        h.u64(scene.occluders().len() as u64);
        for t in scene.occluders() {
            t.vertices
                .iter()
                .flat_map(|v| v.to_array())
                .for_each(|c| h.f64(c));
            h.u32(t.material);
            h.bytes(&[t.two_sided as u8]);
        }
    }
    let grid = &scene.grid();
    grid.dims.iter().for_each(|&d| h.u32(d));
    h.f64(grid.voxel_size);
    grid.origin.to_array().iter().for_each(|&c| h.f64(c));
    h.u64(scene.materials().len() as u64);
    for m in scene.materials() {
        m.reflectance
            .iter()
            .chain(&m.emission)
            .for_each(|&c| h.f32(c));
    }
    // Light from outside changes every bounce's answer.
    h.bytes(&[scene.sky().is_some() as u8, scene.sun().is_some() as u8]);
    if let Some(sky) = &scene.sky() {
        sky.zenith
            .iter()
            .chain(&sky.horizon)
            .for_each(|&c| h.f32(c));
        sky.up.to_array().iter().for_each(|&c| h.f64(c));
    }
    if let Some(sun) = &scene.sun() {
        sun.direction.to_array().iter().for_each(|&c| h.f64(c));
        sun.irradiance.iter().for_each(|&c| h.f32(c));
    }
    h.u64(scene.voxels().len() as u64);
    for (i, v) in scene.voxels().iter().enumerate() {
        v.pos.iter().for_each(|&c| h.u32(c));
        v.normal.to_array().iter().for_each(|&c| h.f32(c));
        h.u32(v.plane);
        h.u32(scene.smooth_surface(i).unwrap_or(u32::MAX));
        h.u32(v.material.front());
        h.u32(v.material.back().unwrap_or(u32::MAX));
        v.area.iter().for_each(|&a| h.f32(a));
        h.u32(scene.proxy(i).map_or(u32::MAX, |p| p as u32));
        h.f32(scene.coverage(i));
        h.f32(scene.side_height(i, 0));
        h.f32(scene.side_height(i, 1));
        if let Some(surfaces) = scene.edge_surfaces(i) {
            h.u32(surfaces.len() as u32);
            for s in surfaces {
                s.normal.to_array().iter().for_each(|&c| h.f32(c));
                h.f32(s.height);
                h.f32(s.area);
                h.u32(s.proxy.unwrap_or(u32::MAX));
                s.leaves_along.to_array().iter().for_each(|&c| h.f32(c));
                h.u32(s.plane);
            }
        }
        if let Some(rim) = scene.free_rim(i) {
            [rim.axis, rim.into, rim.offset]
                .iter()
                .flat_map(|v| v.to_array())
                .for_each(|c| h.f32(c));
        }
    }
    Fingerprint {
        hash: h.0,
        voxels: scene.voxels().len() as u64,
        directions,
        conserve: options.conserve,
        groups: groups.len().max(1) as u32,
    }
}

/// Save `state` of the solve with `fingerprint` at `path`, atomically: a run killed while
/// writing leaves the previous checkpoint intact.
///
/// ```
/// use voxrad::{NoProgress, Scene, SolveHooks, SolveOptions, SolverState, checkpoint};
///
/// let voxels = voxrad::voxelize(&Scene::builtin("furnace").unwrap(), 8)?;
/// let options = SolveOptions::new(100, 4);
/// let path = std::env::temp_dir().join(format!("voxrad-doc-{}.ckpt", std::process::id()));
/// let fingerprint = checkpoint::fingerprint(&voxels, &options);
/// // Save after every bounce; a later run resumes from the file, bit for bit.
/// let mut save = |state: &SolverState| checkpoint::write(&path, &fingerprint, state);
/// let hooks = SolveHooks { on_state: Some(&mut save), ..SolveHooks::default() };
/// let whole = voxrad::solve_with(&voxels, &options, &NoProgress, hooks)?;
/// let state = checkpoint::read(&path, &fingerprint, &options)?;
/// assert_eq!(state.bounces, 4);
/// let hooks = SolveHooks { resume: Some(state), ..SolveHooks::default() };
/// let resumed = voxrad::solve_with(&voxels, &options, &NoProgress, hooks)?;
/// assert_eq!(resumed.radiosity(), whole.radiosity());
/// std::fs::remove_file(&path).unwrap();
/// # Ok::<(), voxrad::Error>(())
/// ```
pub fn write(path: &Path, fingerprint: &Fingerprint, state: &SolverState) -> Result<()> {
    crate::base::files::write_atomic(path, |w| encode(w, fingerprint, state))
}

/// Load the checkpoint at `path` to resume the solve with `expected` fingerprint and
/// `options`. Every way the file can be wrong (missing, not a checkpoint, another scene or
/// other options, more bounces than `options.bounces`, truncated, corrupted) is an input
/// error naming the file.
pub fn read(path: &Path, expected: &Fingerprint, options: &SolveOptions) -> Result<SolverState> {
    let name = path.display();
    let file = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied => {
            Error::input(format!("{name}: cannot read checkpoint: {e}"))
        }
        _ => Error::io(path, e),
    })?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    decode(BufReader::new(file), len, expected, options)
        .map_err(|e| Error::input(format!("{name}: {e}")))
}

/// Write the checkpoint bytes of `state` to `w`.
pub fn encode(
    w: &mut dyn Write,
    fingerprint: &Fingerprint,
    state: &SolverState,
) -> std::io::Result<()> {
    let mut w = Hashing {
        inner: w,
        hash: Fnv::new(),
    };
    w.write_all(MAGIC)?;
    w.write_all(&VERSION.to_le_bytes())?;
    w.write_all(&fingerprint.hash.to_le_bytes())?;
    w.write_all(&fingerprint.voxels.to_le_bytes())?;
    w.write_all(&fingerprint.directions.to_le_bytes())?;
    w.write_all(&[
        fingerprint.conserve as u8,
        state.balance.is_some() as u8,
        !state.sky.is_empty() as u8,
        !state.direct.is_empty() as u8,
    ])?;
    w.write_all(&state.bounces.to_le_bytes())?;
    w.write_all(&fingerprint.groups.to_le_bytes())?;
    write_f32s(&mut w, state.radiosity.as_flattened())?;
    write_f32s(&mut w, state.irradiance.as_flattened())?;
    write_f32s(&mut w, &state.escape_weight)?;
    if let Some(b) = &state.balance {
        write_f32s(&mut w, &b.row)?;
        write_f32s(&mut w, &b.col)?;
    }
    write_f32s(&mut w, state.sky.as_flattened())?;
    write_f32s(&mut w, state.direct.as_flattened())?;
    write_f32s(&mut w, state.step.as_flattened())?;
    for f in state.bounce_flux.iter().chain(&state.group_flux).flatten() {
        w.write_all(&f.to_le_bytes())?;
    }
    let checksum = w.hash.0;
    w.inner.write_all(&checksum.to_le_bytes())
}

/// Read a checkpoint of `len` bytes from `r`, checked against `expected` and `options`.
/// Errors are messages for the user, to be prefixed with the file name.
pub fn decode(
    r: impl Read,
    len: u64,
    expected: &Fingerprint,
    options: &SolveOptions,
) -> std::result::Result<SolverState, String> {
    let mut r = Hashing {
        inner: r,
        hash: Fnv::new(),
    };
    if len < HEADER_BYTES {
        return Err(format!(
            "not a voxrad checkpoint, or truncated ({len} bytes)"
        ));
    }
    let truncated = |e: std::io::Error| format!("cannot read checkpoint: {e}");
    let mut magic = [0u8; 8];
    r.read_exact(&mut magic).map_err(truncated)?;
    if &magic != MAGIC {
        return Err("not a voxrad checkpoint (bad magic number)".into());
    }
    let version = u32::from_le_bytes(take(&mut r).map_err(truncated)?);
    if version != VERSION {
        return Err(format!(
            "checkpoint format version {version}; this voxrad reads version {VERSION}"
        ));
    }
    let hash = u64::from_le_bytes(take(&mut r).map_err(truncated)?);
    let voxels = u64::from_le_bytes(take(&mut r).map_err(truncated)?);
    let directions = u32::from_le_bytes(take(&mut r).map_err(truncated)?);
    let [conserve, balanced, sky_measured, direct_kept] = take(&mut r).map_err(truncated)?;
    let bounces = u32::from_le_bytes(take(&mut r).map_err(truncated)?);
    let groups = u32::from_le_bytes(take(&mut r).map_err(truncated)?);

    let mismatch = |what: String| format!("checkpoint does not match this run: {what}");
    if voxels != expected.voxels {
        return Err(mismatch(format!(
            "it was made for a scene of {voxels} voxels, this one has {}",
            expected.voxels
        )));
    }
    if directions != expected.directions {
        return Err(mismatch(format!(
            "it was made with {directions} directions, this run uses {}",
            expected.directions
        )));
    }
    if conserve > 1 || balanced > 1 || sky_measured > 1 || direct_kept > 1 {
        return Err("corrupted checkpoint (bad flags)".into());
    }
    if (conserve == 1) != expected.conserve {
        return Err(mismatch(format!(
            "it was made {} --conserve, this run is {}",
            if conserve == 1 { "with" } else { "without" },
            if expected.conserve {
                "with it"
            } else {
                "without it"
            }
        )));
    }
    if groups != expected.groups {
        return Err(mismatch(format!(
            "it holds {groups} light group{}, this run {}",
            if groups == 1 { "" } else { "s" },
            expected.groups
        )));
    }
    if hash != expected.hash {
        return Err(mismatch(
            "it was made for another scene (geometry, materials or resolution differ)".into(),
        ));
    }
    if balanced != conserve {
        return Err("corrupted checkpoint (balancing scales missing)".into());
    }
    if bounces > options.bounces {
        return Err(format!(
            "checkpoint holds {bounces} bounces, more than the {} asked for",
            options.bounces
        ));
    }
    // The sizes follow from the scene (checked above), never from the file alone.
    let sides = 2 * voxels;
    let g = groups as u64;
    if direct_kept == 1 && g == 1 {
        return Err("corrupted checkpoint (direct light without light groups)".into());
    }
    let direct = 3 * g * direct_kept as u64;
    // A solve with a later set keeps the last bounce's change from the second bounce on
    // (its fingerprint, checked above, says it has one).
    let stepped = options.later_set().is_some() && bounces >= 2;
    let step = 3 * g * stepped as u64;
    let floats_per_side =
        3 * g + 3 * g + 1 + 2 * balanced as u64 + 3 * sky_measured as u64 + direct + step;
    // The total flux a bounce, and with groups each group's too.
    let fluxes = (bounces as u64 + 1) * if g > 1 { 1 + g } else { 1 };
    let want = HEADER_BYTES + sides * floats_per_side * 4 + fluxes * 24 + 8;
    if len != want {
        return Err(format!(
            "truncated or corrupted checkpoint: {len} bytes, expected {want}"
        ));
    }
    let sides = sides as usize;
    let radiosity = read_triples(&mut r, sides * g as usize).map_err(truncated)?;
    let irradiance = read_triples(&mut r, sides * g as usize).map_err(truncated)?;
    let escape_weight = read_f32s(&mut r, sides).map_err(truncated)?;
    let balance = if balanced == 1 {
        let row = read_f32s(&mut r, sides).map_err(truncated)?;
        let col = read_f32s(&mut r, sides).map_err(truncated)?;
        Some(Balance { row, col })
    } else {
        None
    };
    let sky = match sky_measured {
        1 => read_triples(&mut r, sides).map_err(truncated)?,
        _ => Vec::new(),
    };
    let direct = match direct_kept {
        1 => read_triples(&mut r, sides * g as usize).map_err(truncated)?,
        _ => Vec::new(),
    };
    let step = match stepped {
        true => read_triples(&mut r, sides * g as usize).map_err(truncated)?,
        false => Vec::new(),
    };
    let mut read_fluxes = |n: u64| -> std::io::Result<Vec<[f64; 3]>> {
        let mut fluxes = Vec::with_capacity(n as usize);
        for _ in 0..n {
            let mut f = [0.0f64; 3];
            for c in &mut f {
                *c = f64::from_le_bytes(take(&mut r)?);
            }
            fluxes.push(f);
        }
        Ok(fluxes)
    };
    let bounce_flux = read_fluxes(bounces as u64 + 1).map_err(truncated)?;
    let group_flux = match g > 1 {
        true => read_fluxes((bounces as u64 + 1) * g).map_err(truncated)?,
        false => Vec::new(),
    };
    let computed = r.hash.0;
    let mut stored = [0u8; 8];
    r.inner.read_exact(&mut stored).map_err(truncated)?;
    if u64::from_le_bytes(stored) != computed {
        return Err("corrupted checkpoint (checksum mismatch)".into());
    }
    let state = SolverState {
        bounces,
        radiosity,
        irradiance,
        bounce_flux,
        escape_weight,
        balance,
        direct,
        sky,
        group_flux,
        step,
    };
    state
        .check(sides, g as usize, options)
        .map_err(|e| format!("corrupted checkpoint: {e}"))?;
    Ok(state)
}

fn take<const N: usize>(r: &mut impl Read) -> std::io::Result<[u8; N]> {
    let mut b = [0u8; N];
    r.read_exact(&mut b)?;
    Ok(b)
}

/// Bytes converted and written a block at a time: a per-float call through `dyn Write`
/// would dominate the write of a large state.
fn write_f32s(w: &mut impl Write, values: &[f32]) -> std::io::Result<()> {
    let mut buf = Vec::with_capacity(16 * 1024);
    for block in values.chunks(4096) {
        buf.clear();
        for v in block {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

fn read_f32s(r: &mut impl Read, n: usize) -> std::io::Result<Vec<f32>> {
    let mut out = Vec::with_capacity(n);
    let mut buf = vec![0u8; 16 * 1024];
    while out.len() < n {
        let k = (n - out.len()).min(buf.len() / 4);
        r.read_exact(&mut buf[..4 * k])?;
        out.extend(
            buf[..4 * k]
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        );
    }
    Ok(out)
}

fn read_triples(r: &mut impl Read, n: usize) -> std::io::Result<Vec<[f32; 3]>> {
    let flat = read_f32s(r, 3 * n)?;
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// 64-bit FNV-1a: a stable hash (std's is not guaranteed to stay the same across Rust
/// releases, and a checkpoint must outlive the binary that wrote it). It guards against
/// accidents (another scene, a damaged file), not against forgery.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }

    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }

    fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }

    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
}

/// A reader or writer that hashes every byte going through it.
struct Hashing<T> {
    inner: T,
    hash: Fnv,
}

impl<T: Write> Write for Hashing<T> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.bytes(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<T: Read> Read for Hashing<T> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hash.bytes(&buf[..n]);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::directions::DirectionSet;

    fn fp() -> Fingerprint {
        Fingerprint {
            hash: 0x1234_5678_9abc_def0,
            voxels: 3,
            directions: 42,
            conserve: true,
            groups: 1,
        }
    }

    fn state(balanced: bool) -> SolverState {
        let sides = 6;
        SolverState {
            bounces: 2,
            radiosity: (0..sides).map(|k| [k as f32, 0.5, -1.25]).collect(),
            irradiance: (0..sides)
                .map(|k| [1.0 / (k as f32 + 3.0), 0.0, 7.0])
                .collect(),
            bounce_flux: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.1, 0.2, 0.3]],
            escape_weight: (0..sides).map(|k| k as f32 * 0.01).collect(),
            balance: balanced.then(|| Balance {
                row: (0..sides).map(|k| 1.0 + k as f32).collect(),
                col: (0..sides).map(|k| 2.0 - k as f32).collect(),
            }),
            direct: Vec::new(),
            sky: (0..sides).map(|k| [0.25 * k as f32, 1.0, 2.0]).collect(),
            group_flux: Vec::new(),
            step: Vec::new(),
        }
    }

    /// `state(balanced)` as a solve of two light groups would leave it, with direct light.
    fn grouped_state(balanced: bool) -> SolverState {
        let one = state(balanced);
        let twice = |v: &[[f32; 3]]| v.iter().flat_map(|x| [*x, x.map(|c| c * 3.0)]).collect();
        SolverState {
            radiosity: twice(&one.radiosity),
            irradiance: twice(&one.irradiance),
            direct: twice(&one.irradiance),
            group_flux: one
                .bounce_flux
                .iter()
                .flat_map(|f| [f.map(|c| c * 0.25), f.map(|c| c * 0.75)])
                .collect(),
            ..one
        }
    }

    #[test]
    fn grouped_round_trip_is_exact() {
        let fp = Fingerprint { groups: 2, ..fp() };
        for balanced in [false, true] {
            let state = grouped_state(balanced);
            let fp = Fingerprint {
                conserve: balanced,
                ..fp
            };
            assert_eq!(decoded(&bytes(&fp, &state), &fp, 5), Ok(state));
        }
    }

    fn bytes(fp: &Fingerprint, state: &SolverState) -> Vec<u8> {
        let mut out = Vec::new();
        encode(&mut out, fp, state).unwrap();
        out
    }

    fn options(conserve: bool, bounces: u32) -> SolveOptions {
        SolveOptions {
            conserve,
            ..SolveOptions::new(42, bounces)
        }
    }

    fn decoded(
        b: &[u8],
        fp: &Fingerprint,
        bounces: u32,
    ) -> std::result::Result<SolverState, String> {
        decode(b, b.len() as u64, fp, &options(fp.conserve, bounces))
    }

    #[test]
    fn round_trip_is_exact() {
        for balanced in [true, false] {
            let fp = Fingerprint {
                conserve: balanced,
                ..fp()
            };
            let s = state(balanced);
            let b = bytes(&fp, &s);
            assert_eq!(&b[..8], MAGIC);
            let extra = if balanced { 2 * 6 * 4 } else { 0 };
            assert_eq!(
                b.len() as u64,
                HEADER_BYTES + 6 * (7 + 3) * 4 + extra + 3 * 24 + 8
            );
            assert_eq!(decoded(&b, &fp, 2).unwrap(), s);
            // More bounces asked for than done: fine, the solve goes on from here.
            assert_eq!(decoded(&b, &fp, 10).unwrap(), s);
        }
    }

    #[test]
    fn every_truncation_is_refused() {
        let b = bytes(&fp(), &state(true));
        for cut in 0..b.len() {
            assert!(decoded(&b[..cut], &fp(), 2).is_err(), "cut at {cut}");
        }
        // The stated length must be the real one: a reader ending early is an error too.
        assert!(decode(&b[..b.len() - 1], b.len() as u64, &fp(), &options(true, 2)).is_err());
    }

    #[test]
    fn damaged_bytes_are_refused() {
        let b = bytes(&fp(), &state(true));
        // Every single flipped bit anywhere: header checks or the checksum catch it.
        for at in 0..b.len() {
            let mut d = b.clone();
            d[at] ^= 0x10;
            assert!(decoded(&d, &fp(), 2).is_err(), "flip at {at}");
        }
        let e = decoded(b"garbage that is long enough to be a header.....", &fp(), 2);
        assert!(e.unwrap_err().contains("not a voxrad checkpoint"));
    }

    #[test]
    fn mismatches_are_named() {
        let b = bytes(&fp(), &state(true));
        let cases = [
            (Fingerprint { voxels: 4, ..fp() }, "3 voxels"),
            (
                Fingerprint {
                    directions: 40,
                    ..fp()
                },
                "42 directions",
            ),
            (
                Fingerprint {
                    conserve: false,
                    ..fp()
                },
                "conserve",
            ),
            (Fingerprint { hash: 1, ..fp() }, "another scene"),
        ];
        for (other, expect) in cases {
            let e = decoded(&b, &other, 2).unwrap_err();
            assert!(e.contains("does not match") && e.contains(expect), "{e}");
        }
        let e = decoded(&b, &fp(), 1).unwrap_err();
        assert!(e.contains("2 bounces, more than the 1"), "{e}");
    }

    #[test]
    fn sizes_come_from_the_scene_not_the_file() {
        // A header claiming a huge scene is refused by the voxel count check before any
        // array is allocated.
        let mut b = bytes(&fp(), &state(true));
        b[20..28].copy_from_slice(&u64::MAX.to_le_bytes());
        let e = decoded(&b, &fp(), 2).unwrap_err();
        assert!(e.contains("voxels"), "{e}");
        let mut b = bytes(&fp(), &state(true));
        b[34..38].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decoded(&b, &fp(), u32::MAX).is_err());
    }

    #[test]
    fn fingerprint_directions_are_the_sphere_used() {
        for n in [1, 50, 1000, 4000] {
            let f = fingerprint(&empty_scene(), &SolveOptions::new(n, 1));
            assert_eq!(f.directions as usize, DirectionSet::with_at_least(n).len());
        }
    }

    #[test]
    fn fingerprint_sees_options_and_scene() {
        let scene = crate::scene::Scene::builtin("furnace").unwrap();
        let a = crate::voxels::voxelize::voxelize(&scene, 8).unwrap();
        let b = crate::voxels::voxelize::voxelize(&scene, 9).unwrap();
        let o = SolveOptions::new(100, 1);
        let base = fingerprint(&a, &o);
        assert_eq!(base, fingerprint(&a, &SolveOptions::new(100, 7)));
        assert_ne!(base.hash, fingerprint(&b, &o).hash);
        assert_ne!(base.hash, fingerprint(&a, &SolveOptions::new(300, 1)).hash);
        let conserving = SolveOptions {
            conserve: true,
            ..o
        };
        assert_ne!(base.hash, fingerprint(&a, &conserving).hash);
        let mut brighter = scene.clone();
        brighter.materials[0].emission[0] += 1.0;
        let c = crate::voxels::voxelize::voxelize(&brighter, 8).unwrap();
        assert_ne!(base.hash, fingerprint(&c, &o).hash);
    }

    fn empty_scene() -> VoxelScene {
        let grid = crate::geom::grid::Grid {
            origin: glam::DVec3::ZERO,
            voxel_size: 1.0,
            dims: [1, 1, 1],
        };
        VoxelScene::new(grid, Vec::new(), Vec::new())
    }

    #[test]
    fn write_and_read_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.bin");
        write(&path, &fp(), &state(true)).unwrap();
        assert_eq!(read(&path, &fp(), &options(true, 5)).unwrap(), state(true));
        let e = read(&dir.path().join("nope"), &fp(), &options(true, 5)).unwrap_err();
        assert!(e.is_input() && e.to_string().contains("nope"), "{e}");
        std::fs::write(&path, b"VOXRADCK").unwrap();
        let e = read(&path, &fp(), &options(true, 5)).unwrap_err();
        assert!(e.is_input() && e.to_string().contains("ck.bin"), "{e}");
    }
}
