//! Output files: images (PNG, EXR), the solved voxels as a PLY point cloud, and run stats.
//!
//! Every file is written through [`write_atomic`]: an interrupted or failed run never leaves
//! a truncated file behind that could be mistaken for a result.

use std::io::{BufWriter, Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

use crate::output::display::Display;
use crate::output::render::{Image, to_srgb8};
use crate::transport::solver::Solution;
use crate::voxels::voxelize::VoxelScene;
use crate::{Error, Result};

/// Write the file at `path` all or nothing.
///
/// `write` gets a buffered writer to a temporary file in the same directory; on success the
/// temporary is flushed and renamed over `path` (atomic on POSIX file systems), on failure it
/// is removed and `path` is left as it was. A missing directory is an input error (the user
/// named it), reported before anything is written. While it is written, the temporary file
/// is listed for [`abandon_writes`], so a process stopped by a signal leaves none behind.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    write_atomic_in(&IN_FLIGHT, path, write)
}

/// Remove every temporary file that [`write_atomic`] is writing now, and make every later
/// call fail: for a handler of SIGINT or SIGTERM that is about to end the process, so that
/// it leaves no partial file (a file already renamed into place is complete and stays).
/// Returns the number of files removed.
pub fn abandon_writes() -> usize {
    IN_FLIGHT.abandon()
}

/// Write every output of `work` all or nothing: each [`write_atomic`] inside it leaves its
/// finished temporary file in place, and only when `work` succeeds are they all renamed
/// into place; if it fails, none is. So a run whose third output fails leaves neither of
/// the first two (nor a stale mix of old and new results). Nested calls join the outer
/// group. The group is the calling thread's: writes must be made on it.
pub fn write_group<T, E: From<Error>>(
    work: impl FnOnce() -> std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    let outer = GROUP.with_borrow_mut(|group| {
        let outer = group.is_some();
        if !outer {
            *group = Some(Vec::new());
        }
        outer
    });
    let result = work();
    if outer {
        return result;
    }
    let pending = GROUP.with_borrow_mut(Option::take).unwrap_or_default();
    match result {
        Ok(value) => {
            for (temp, path) in pending {
                IN_FLIGHT.commit(temp, &path)?;
            }
            Ok(value)
        }
        // Dropping the temporary paths deletes them.
        Err(e) => {
            for (temp, _) in &pending {
                IN_FLIGHT.lock().1.retain(|p| p != &**temp);
            }
            drop(pending);
            Err(e)
        }
    }
}

/// The finished temporary files of the open [`write_group`], and their targets. Per
/// thread: a group holds the writes its own code makes, not those of other threads.
type Pending = Vec<(tempfile::TempPath, PathBuf)>;
thread_local! {
    static GROUP: std::cell::RefCell<Option<Pending>> = const { std::cell::RefCell::new(None) };
}

/// The temporary files being written, and whether writing has been stopped.
struct InFlight(Mutex<(bool, Vec<PathBuf>)>);

static IN_FLIGHT: InFlight = InFlight(Mutex::new((false, Vec::new())));

impl InFlight {
    fn lock(&self) -> MutexGuard<'_, (bool, Vec<PathBuf>)> {
        // A writer that panicked leaves a valid list: the lock's poison carries no meaning.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn abandon(&self) -> usize {
        let mut guard = self.lock();
        guard.0 = true;
        guard
            .1
            .drain(..)
            .filter(|p| std::fs::remove_file(p).is_ok())
            .count()
    }

    /// Rename a finished temporary file into place, unless the run was stopped.
    fn commit(&self, temp: tempfile::TempPath, path: &Path) -> Result<()> {
        let mut guard = self.lock();
        if guard.0 {
            return Err(InFlight::stopped(path));
        }
        let listed = temp.to_path_buf();
        let result = temp.persist(path).map_err(|e| Error::io(path, e.error));
        guard.1.retain(|p| *p != listed);
        result
    }

    fn stopped(path: &Path) -> Error {
        Error::Other(format!(
            "{}: not written: the run was stopped",
            path.display()
        ))
    }
}

/// Takes a temporary file off the list when its writer is done with it, on any path.
struct Listed<'a>(&'a InFlight, PathBuf);

impl Drop for Listed<'_> {
    fn drop(&mut self) {
        self.0.lock().1.retain(|p| *p != self.1);
    }
}

fn write_atomic_in(
    in_flight: &InFlight,
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = check_output_path(path)?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".voxrad-").suffix(".tmp");
    #[cfg(unix)]
    {
        // NamedTempFile defaults to 0600; outputs are ordinary files, readable by others.
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let io_err = |e| Error::io(path, e);
    // Created and listed under one lock: a signal handler either sees the file or runs
    // before it exists (and then it is never created).
    let (temp, _listed) = {
        let mut guard = in_flight.lock();
        if guard.0 {
            return Err(InFlight::stopped(path));
        }
        let temp = builder.tempfile_in(dir).map_err(io_err)?;
        guard.1.push(temp.path().to_path_buf());
        let listed = Listed(in_flight, temp.path().to_path_buf());
        (temp, listed)
    };
    let mut out = BufWriter::new(temp);
    write(&mut out).map_err(io_err)?;
    // Dropping `temp` on any error below deletes the temporary file.
    let temp = out.into_inner().map_err(|e| io_err(e.into_error()))?;
    temp.as_file().sync_all().map_err(io_err)?;
    let temp = temp.into_temp_path();
    let temp = if std::ptr::eq(in_flight, &IN_FLIGHT) {
        GROUP.with_borrow_mut(|group| match group.as_mut() {
            Some(pending) => {
                // Renamed with the rest of its group; listed for a signal until then.
                std::mem::forget(_listed);
                pending.push((temp, path.to_path_buf()));
                None
            }
            None => Some(temp),
        })
    } else {
        Some(temp)
    };
    let Some(temp) = temp else {
        return Ok(());
    };
    // Renamed under the lock, so a handler never removes a file that is no longer ours.
    in_flight.commit(temp, path)
}

/// Check that a file can be written in `path`'s directory by creating (and removing) a
/// temporary file there: a directory that exists but refuses files (read-only, `/proc`)
/// fails before the work rather than after it.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = check_output_path(path)?;
    tempfile::Builder::new()
        .prefix(".voxrad-probe-")
        .tempfile_in(dir)
        .map(drop)
        .map_err(|e| {
            Error::input(format!(
                "{}: cannot write in {}: {e}",
                path.display(),
                dir.display()
            ))
        })
}

/// Check that a file can be created at `path`: its directory exists and `path` is not
/// itself a directory. Returns the directory.
///
/// Both are input errors (the user named the path). Callers with a long computation ahead
/// check their outputs first, so that a typo fails at once rather than after the work.
pub fn check_output_path(path: &Path) -> Result<&Path> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::input(format!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    if path.is_dir() {
        return Err(Error::input(format!("{}: is a directory", path.display())));
    }
    Ok(dir)
}

/// Write `image` as an 8-bit sRGB PNG, shown through `display` (exposure, tone curve).
pub fn write_png(path: &Path, image: &Image, display: &Display) -> Result<()> {
    write_png_rgb8(path, image.width, image.height, &to_srgb8(image, display))
}

/// Write `rgb` (`RGBRGB...` 8-bit sRGB, row-major from the top) as a PNG.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    use image::ImageEncoder;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::Other(format!("{}: PNG encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| w.write_all(&png))
}

/// Write `image` as an OpenEXR file of linear RGB `f32` radiance, for HDR viewing or
/// re-exposure without re-solving.
pub fn write_exr(path: &Path, image: &Image) -> Result<()> {
    use exr::prelude::{Image as ExrImage, SpecificChannels, Vec2, WritableImage};
    let (w, h) = (image.width as usize, image.height as usize);
    if image.pixels.len() != w * h {
        return Err(Error::Other(format!(
            "{}: image has {} pixels, expected {w} x {h}",
            path.display(),
            image.pixels.len()
        )));
    }
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let [r, g, b] = image.pixels[y * w + x];
        (r, g, b)
    });
    let mut exr = Cursor::new(Vec::new());
    // Compressed on one thread: parallel blocks land in the file in whatever order they
    // finish, so two runs would write different bytes for the same image.
    ExrImage::from_channels((w, h), channels)
        .write()
        .non_parallel()
        .to_buffered(&mut exr)
        .map_err(|e| Error::Other(format!("{}: EXR encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| w.write_all(exr.get_ref()))
}

/// Bytes per vertex of a binary PLY from [`write_ply`]: 12 floats and 3 bytes.
pub const PLY_VERTEX_BYTES: usize = 12 * 4 + 3;

/// Write the solved voxels as a PLY point cloud: one vertex per lit side.
///
/// Each voxel gives a vertex for its front side and, when two-sided, one for its back side,
/// with properties (in order) `x y z` (voxel centre), `nx ny nz` (that side's normal),
/// `radiosity_{r,g,b}`, `irradiance_{r,g,b}` (floats) and `red green blue` (uchar: the
/// radiance `B / pi` through `display`, as in the PNG, so viewers show the lighting).
/// Binary little-endian unless `ascii`.
pub fn write_ply(
    path: &Path,
    scene: &VoxelScene,
    solution: &Solution,
    ascii: bool,
    display: &Display,
) -> Result<()> {
    crate::output::export::check_solution(path, scene, solution)?;
    // Backing voxels are blockers behind a surface, not part of it: not exported.
    let exported = |i: usize| crate::output::export::exported(scene, i);
    let count: usize = scene
        .voxels
        .iter()
        .enumerate()
        .filter(|(i, _)| exported(*i))
        .map(|(_, v)| if v.two_sided() { 2 } else { 1 })
        .sum();
    write_atomic(path, |w| {
        write!(
            w,
            "ply\nformat {} 1.0\ncomment voxrad discrete radiosity: one vertex per lit voxel side\n\
             element vertex {count}\n",
            if ascii {
                "ascii"
            } else {
                "binary_little_endian"
            }
        )?;
        for name in ["x", "y", "z", "nx", "ny", "nz"] {
            writeln!(w, "property float {name}")?;
        }
        for quantity in ["radiosity", "irradiance"] {
            for c in ["r", "g", "b"] {
                writeln!(w, "property float {quantity}_{c}")?;
            }
        }
        for name in ["red", "green", "blue"] {
            writeln!(w, "property uchar {name}")?;
        }
        writeln!(w, "end_header")?;

        for (i, voxel) in scene
            .voxels
            .iter()
            .enumerate()
            .filter(|(i, _)| exported(*i))
        {
            let centre = scene.grid.center(voxel.pos).as_vec3().to_array();
            for s in 0..if voxel.two_sided() { 2 } else { 1 } {
                let normal = voxel.side_normal(s).to_array();
                let b = solution.radiosity[2 * i + s];
                let h = solution.irradiance[2 * i + s];
                let colour = display.srgb8(b.map(|c| c * std::f32::consts::FRAC_1_PI));
                let floats = centre.iter().chain(&normal).chain(&b).chain(&h);
                if ascii {
                    // `+ 0.0` turns -0 into 0, which reads better.
                    let mut line = floats
                        .map(|f| (f + 0.0).to_string())
                        .collect::<Vec<_>>()
                        .join(" ");
                    for c in colour {
                        line.push(' ');
                        line.push_str(&c.to_string());
                    }
                    writeln!(w, "{line}")?;
                } else {
                    for f in floats {
                        w.write_all(&f.to_le_bytes())?;
                    }
                    w.write_all(&colour)?;
                }
            }
        }
        Ok(())
    })
}

/// Wall-clock seconds of each phase of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Seconds {
    pub voxelize: f64,
    pub solve: f64,
    pub total: f64,
}

/// What a run did and what it cost, written as JSON by `--stats` so runs can be compared
/// and regressions in time or memory caught by scripts.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Surface voxels.
    pub voxels: usize,
    /// Sphere directions used by the solver.
    pub directions: usize,
    /// Shadow rays per side towards small emitters (`--directions-scheme direct`); 0 when
    /// the directions carried all the light.
    pub shadow_rays: u32,
    /// Bounces computed.
    pub bounces: u32,
    /// Voxels along the longest side of the scene bounds.
    pub resolution: u32,
    /// Edge of one voxel, scene units.
    pub voxel_size: f64,
    pub seconds: Seconds,
    /// Peak resident set size of the process ([`peak_rss_bytes`]).
    pub peak_rss_bytes: u64,
    /// The memory the run was estimated to need beforehand
    /// ([`estimated_solve_bytes`](crate::transport::solver::estimated_solve_bytes) and the image).
    pub estimated_bytes: u64,
    /// Total power leaving all surfaces after each bounce (index 0 is emission).
    pub bounce_flux: Vec<[f64; 3]>,
    /// Per bounce from the first, the relative change of each channel's flux, which is
    /// also the relative L1 residual ([`Solution::bounce_residuals`](crate::transport::solver::Solution::bounce_residuals)).
    pub bounce_residual: Vec<[f64; 3]>,
    /// The estimate of the bounces not computed, with `--remainder`.
    pub remainder: Option<crate::transport::solver::Remainder>,
    /// Power from emitters, from outside (sky, sun), absorbed, and escaping.
    pub power: Option<crate::transport::solver::PowerBalance>,
    /// The scale of a false-colour render (`render --false-color`), absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub false_colour: Option<FalseColourScale>,
}

/// The irradiance range a false-colour image's colour map spans, W/m².
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FalseColourScale {
    pub min: f32,
    pub max: f32,
    /// `"linear"` or `"log"`.
    pub scale: &'static str,
}

/// Write `stats` as pretty-printed JSON.
pub fn write_stats(path: &Path, stats: &Stats) -> Result<()> {
    let json = serde_json::to_vec_pretty(stats)
        .map_err(|e| Error::Other(format!("{}: JSON encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| {
        w.write_all(&json)?;
        w.write_all(b"\n")
    })
}

/// Peak resident set size of this process in bytes (`VmHWM` in `/proc/self/status`), or 0
/// where that is unavailable (not Linux).
pub fn peak_rss_bytes() -> u64 {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return 0;
    };
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Material;
    use crate::voxels::voxelize::{Grid, NO_MATERIAL, Voxel};
    use glam::{DVec3, Vec3};

    fn scene() -> (VoxelScene, Solution) {
        let voxel = |pos, two_sided: bool| Voxel {
            pos,
            normal: Vec3::Y,
            plane: 0,
            material: [0, if two_sided { 0 } else { NO_MATERIAL }],
            area: [1.0, 0.0],
        };
        let grid = Grid {
            origin: DVec3::new(-1.0, 0.0, 0.0),
            voxel_size: 0.5,
            dims: [4, 4, 4],
        };
        let voxels = vec![
            voxel([0, 0, 0], false),
            voxel([1, 0, 0], true),
            voxel([2, 3, 1], false),
        ];
        let materials = vec![Material {
            name: "m".into(),
            reflectance: [0.5; 3],
            emission: [0.0; 3],
        }];
        let scene = VoxelScene::new(grid, voxels, materials);
        let solution = Solution {
            radiosity: (0..6)
                .map(|k| [k as f32, 0.0, std::f32::consts::PI])
                .collect(),
            irradiance: (0..6).map(|k| [0.0, k as f32, 0.0]).collect(),
            bounce_flux: vec![[1.0; 3]],
            directions: 10,
            bounces: 1,
            ..Solution::default()
        };
        (scene, solution)
    }

    /// The header text up to and including `end_header\n`, and the body.
    fn split_ply(bytes: &[u8]) -> (String, &[u8]) {
        let end = b"end_header\n";
        let at = bytes
            .windows(end.len())
            .position(|w| w == end)
            .expect("no end_header")
            + end.len();
        (
            String::from_utf8(bytes[..at].to_vec()).unwrap(),
            &bytes[at..],
        )
    }

    const PROPERTIES: &str = "property float x\nproperty float y\nproperty float z\n\
        property float nx\nproperty float ny\nproperty float nz\n\
        property float radiosity_r\nproperty float radiosity_g\nproperty float radiosity_b\n\
        property float irradiance_r\nproperty float irradiance_g\nproperty float irradiance_b\n\
        property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";

    #[test]
    fn ply_binary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        let (scene, solution) = scene();
        write_ply(&path, &scene, &solution, false, &Display::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (header, body) = split_ply(&bytes);
        assert!(
            header.starts_with("ply\nformat binary_little_endian 1.0\n"),
            "{header}"
        );
        assert!(header.contains("element vertex 4\n"), "{header}");
        assert!(header.ends_with(PROPERTIES), "{header}");
        assert_eq!(body.len(), 4 * PLY_VERTEX_BYTES);
        let float = |v: usize, k: usize| {
            let at = v * PLY_VERTEX_BYTES + 4 * k;
            f32::from_le_bytes(body[at..at + 4].try_into().unwrap())
        };
        // Vertex 2 is the back side of voxel 1: centre (-0.25, 0.25, 0.25), normal -y, B = (3, 0, pi).
        assert_eq!(
            (0..3).map(|k| float(2, k)).collect::<Vec<_>>(),
            [-0.25, 0.25, 0.25]
        );
        assert_eq!(
            (3..6).map(|k| float(2, k)).collect::<Vec<_>>(),
            [0.0, -1.0, 0.0]
        );
        assert_eq!(float(2, 6), 3.0);
        assert_eq!(float(2, 10), 3.0);
        // Vertex 3 is voxel 2's front: solution index 4. Colour: radiance (4/pi, 0, 1).
        assert_eq!(float(3, 6), 4.0);
        assert_eq!(&body[3 * PLY_VERTEX_BYTES + 48..], &[255, 0, 255]);
    }

    #[test]
    fn ply_ascii() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        let (scene, solution) = scene();
        write_ply(&path, &scene, &solution, true, &Display::clamp(-2.0)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let (header, body) = split_ply(text.as_bytes());
        assert!(header.starts_with("ply\nformat ascii 1.0\n"), "{header}");
        assert!(header.contains("element vertex 4\n"));
        assert!(header.ends_with(PROPERTIES));
        let lines = std::str::from_utf8(body)
            .unwrap()
            .lines()
            .collect::<Vec<_>>();
        assert_eq!(lines.len(), 4);
        assert!(lines.iter().all(|l| l.split(' ').count() == 15));
        assert!(
            lines[2].starts_with("-0.25 0.25 0.25 0 -1 0 3 0 "),
            "{}",
            lines[2]
        );
        // Blue radiance 1.0 at -2 EV: 0.25 -> sRGB 137.
        assert!(lines[0].ends_with(" 0 0 137"), "{}", lines[0]);
    }

    #[test]
    fn ply_rejects_mismatched_solution() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        let (scene, _) = scene();
        assert!(
            write_ply(
                &path,
                &scene,
                &Solution::default(),
                false,
                &Display::default()
            )
            .is_err()
        );
        assert!(!path.exists());
    }

    /// Regression: a run whose last output failed left the earlier ones in place.
    #[test]
    fn a_group_writes_all_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        let missing = dir.path().join("no/such/dir/c.txt");
        let failed: Result<()> = write_group(|| {
            write_atomic(&a, |w| w.write_all(b"a"))?;
            write_atomic(&b, |w| w.write_all(b"b"))?;
            // Until the group succeeds, nothing is in place.
            assert!(!a.exists() && !b.exists());
            write_atomic(&missing, |w| w.write_all(b"c"))
        });
        assert!(failed.is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(names.is_empty(), "left behind: {names:?}");
        let ours = |list: &[PathBuf]| list.iter().any(|p| p.starts_with(dir.path()));
        assert!(!ours(&IN_FLIGHT.lock().1), "temporaries still listed");
        let done: Result<()> = write_group(|| {
            write_atomic(&a, |w| w.write_all(b"a"))?;
            write_atomic(&b, |w| w.write_all(b"b"))
        });
        done.unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"a");
        assert_eq!(std::fs::read(&b).unwrap(), b"b");
        assert!(!ours(&IN_FLIGHT.lock().1));
    }

    #[test]
    fn atomic_write_leaves_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        let err = write_atomic(&path, |w| {
            w.write_all(&[0; 100_000])?;
            Err(std::io::Error::other("boom"))
        })
        .unwrap_err();
        assert!(
            err.to_string().contains("boom") && err.to_string().contains("out.bin"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "temp file left behind"
        );

        // An existing file is left untouched by a failed write, replaced by a good one.
        std::fs::write(&path, b"old").unwrap();
        write_atomic(&path, |_| Err(std::io::Error::other("boom"))).unwrap_err();
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        write_atomic(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn abandoned_writes_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        let in_flight = InFlight(Mutex::new((false, Vec::new())));
        let (started, start) = std::sync::mpsc::channel();
        let (release, released) = std::sync::mpsc::channel::<()>();
        std::thread::scope(|s| {
            let (list, target) = (&in_flight, &path);
            let writer = s.spawn(move || {
                write_atomic_in(list, target, |w| {
                    w.write_all(&[1; 100_000])?;
                    w.flush()?;
                    started.send(()).unwrap();
                    released.recv().unwrap();
                    w.write_all(b"more")
                })
            });
            // The writer is inside its write: its temporary file exists and is listed.
            start.recv().unwrap();
            assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
            assert_eq!(in_flight.abandon(), 1);
            assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
            release.send(()).unwrap();
            let err = writer.join().unwrap().unwrap_err();
            assert!(err.to_string().contains("stopped"), "{err}");
        });
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        // Nothing new is started once stopped.
        let err = write_atomic_in(&in_flight, &path, |w| w.write_all(b"x")).unwrap_err();
        assert!(err.to_string().contains("stopped"), "{err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        assert!(in_flight.lock().1.is_empty());
    }

    #[test]
    fn finished_writes_are_not_listed() {
        let dir = tempfile::tempdir().unwrap();
        let in_flight = InFlight(Mutex::new((false, Vec::new())));
        write_atomic_in(&in_flight, &dir.path().join("a"), |w| w.write_all(b"a")).unwrap();
        write_atomic_in(&in_flight, &dir.path().join("b"), |_| {
            Err(std::io::Error::other("no"))
        })
        .unwrap_err();
        assert!(in_flight.lock().1.is_empty());
        assert_eq!(in_flight.abandon(), 0);
        assert_eq!(std::fs::read(dir.path().join("a")).unwrap(), b"a");
    }

    #[test]
    fn atomic_write_missing_directory_is_input_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nope").join("out.png");
        let err = write_atomic(&path, |w| w.write_all(b"x")).unwrap_err();
        assert!(err.is_input());
        assert!(err.to_string().contains("nope"), "{err}");
    }

    fn gradient() -> Image {
        let (width, height) = (5, 3);
        let pixels = (0..width * height)
            .map(|i| [i as f32 / 15.0, 0.5, if i % 2 == 0 { 2.0 } else { 0.0 }])
            .collect();
        Image {
            width,
            height,
            pixels,
        }
    }

    #[test]
    fn png_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.png");
        let img = gradient();
        write_png(&path, &img, &Display::default()).unwrap();
        let back = image::open(&path).unwrap().into_rgb8();
        assert_eq!(back.dimensions(), (5, 3));
        assert_eq!(back.into_raw(), to_srgb8(&img, &Display::default()));
    }

    #[test]
    fn exr_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.exr");
        let img = gradient();
        write_exr(&path, &img).unwrap();
        let back = exr::prelude::read_first_rgba_layer_from_file(
            &path,
            |res, _| vec![[0.0f32; 3]; res.width() * res.height()],
            move |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * 5 + pos.x()] = [r, g, b];
            },
        )
        .unwrap();
        let size = back.layer_data.size;
        assert_eq!((size.width(), size.height()), (5, 3));
        assert_eq!(back.layer_data.channel_data.pixels, img.pixels);
    }

    #[test]
    fn exr_bytes_do_not_depend_on_the_threads() {
        // Many blocks of scanlines: compressed in parallel, they came out in any order.
        let (width, height) = (64u32, 512u32);
        let image = Image {
            width,
            height,
            pixels: (0..width * height)
                .map(|i| [i as f32, (i % 7) as f32, (i % 13) as f32 * 0.5])
                .collect(),
        };
        let dir = tempfile::tempdir().unwrap();
        let first = dir.path().join("first.exr");
        write_exr(&first, &image).unwrap();
        let expected = std::fs::read(&first).unwrap();
        for k in 0..8 {
            let again = dir.path().join(format!("again{k}.exr"));
            write_exr(&again, &image).unwrap();
            assert!(
                std::fs::read(&again).unwrap() == expected,
                "write {k} differs"
            );
        }
    }

    #[test]
    fn stats_json() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("stats.json");
        let stats = Stats {
            voxels: 3,
            bounce_flux: vec![[1.0, 2.0, 3.0]],
            ..Stats::default()
        };
        write_stats(&path, &stats).unwrap();
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        for key in [
            "voxels",
            "directions",
            "bounces",
            "resolution",
            "voxel_size",
            "peak_rss_bytes",
            "estimated_bytes",
            "bounce_flux",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
        for key in ["voxelize", "solve", "total"] {
            assert!(json["seconds"].get(key).is_some(), "missing seconds.{key}");
        }
        assert_eq!(json["bounce_flux"][0][2], 3.0);
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn peak_rss_is_known_on_linux() {
        assert!(peak_rss_bytes() > 0);
    }
}
