//! The subcommands `render` and `solve`: arguments checked before any work, the
//! library's pipeline run with a progress bar, the outputs written all or nothing, and
//! the summary line.

use std::path::{Path, PathBuf};
use std::time::Instant;

use voxrad::output::display::Display;
use voxrad::output::falsecolour::FalseColourOptions;
use voxrad::output::formats::{MeshFormat, VoxelFormat};
use voxrad::output::image::ImageSize;
use voxrad::output::render::{ImageOptions, Look};
use voxrad::output::stats::FalseColourScale;
use voxrad::pipeline::{Hooks, Request, Solved};
use voxrad::scene::Scene;
use voxrad::transport::progress::{NoProgress, Progress};

use crate::args::{Common, LookArg, RenderArgs, SolveArgs, positive};
use crate::input;
use crate::progress::Bar;

/// The pipeline's request from the flags shared by `render` and `solve`.
pub(crate) fn request(common: &Common) -> Request {
    Request {
        resolution: common.resolution,
        directions: common.directions,
        later_directions: common.later_directions,
        bounces: common.bounces,
        conserve: common.conserve,
        tolerance: common.tolerance,
        remainder: common.remainder,
        scheme: common.directions_scheme.into(),
        shadow_rays: common.shadow_rays,
        max_memory: common.max_memory,
        max_voxels: common.max_voxels,
        checkpoint: common.checkpoint.clone(),
        resume: common.resume.clone(),
        light_groups: common.light_groups,
        ambient_occlusion: common.ao,
        ao_distance: common.ao_distance,
    }
}

/// How display colours are made from `--exposure` and `--tone-map`.
pub(crate) fn display(common: &Common) -> Display {
    // Colours show B / pi; the ambient occlusion's fraction is shown as B itself.
    let ao = if common.ao {
        std::f32::consts::PI.log2()
    } else {
        0.0
    };
    Display::new(common.exposure + ao, common.tone_map)
}

/// Load the scene, check what the command needs beyond the solve (`extra_bytes`, which may
/// refuse the scene), and solve it with a progress bar, on `--threads` threads' pool.
fn solve_scene(
    common: &Common,
    start: Instant,
    extra_bytes: &dyn Fn(&Scene) -> anyhow::Result<u64>,
) -> anyhow::Result<Solved> {
    let mut request = request(common);
    // In a cluster only rank 0 talks and writes (the checkpoint too); a plain run leads.
    let quiet = common.quiet || !crate::leads();
    if !crate::leads() {
        request.checkpoint = None;
    }
    let mut scene = Scene::load(&common.scene)?;
    if !quiet {
        for warning in &scene.warnings {
            eprintln!("warning: {warning}");
        }
    }
    request.apply(&mut scene)?;
    let extra = extra_bytes(&scene)?;
    let bar = (!quiet).then(|| Bar::new("solving", start));
    let progress: &dyn Progress = match &bar {
        Some(bar) => bar,
        None => &NoProgress,
    };
    #[cfg(feature = "mpi")]
    let mut share = crate::cluster::share();
    let hooks = Hooks {
        progress,
        extra_bytes: extra,
        #[cfg(feature = "mpi")]
        share: share
            .as_mut()
            .map(|s| s as &mut dyn voxrad::transport::hooks::WorkShare),
        ..Hooks::default()
    };
    let solved = voxrad::pipeline::solve(scene, &request, hooks);
    #[cfg(feature = "mpi")]
    if let Some(share) = &share {
        crate::cluster::note(share.agreement());
    }
    if let Some(bar) = &bar {
        bar.finish();
    }
    let solved = solved?;
    #[cfg(feature = "mpi")]
    if let Some(share) = &share {
        crate::cluster::set_stats(share.gather_timings());
    }
    if !quiet {
        for warning in solved.warnings() {
            eprintln!("warning: {warning}");
        }
    }
    Ok(solved)
}

pub(crate) fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let common = &args.common;
    common.validate()?;
    if args.scale_max.is_some_and(|m| !(m.is_finite() && m > 0.0)) {
        return Err(input("--scale-max: must be a positive number of W/m²"));
    }
    check_image_size(args.width, args.height)?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&common.scene, "png"));
    // `-o x.exr` wrote PNG bytes under an EXR name, which readers then reject.
    if let Some(ext) = output.extension().and_then(|e| e.to_str()) {
        if !ext.eq_ignore_ascii_case("png") {
            return Err(input(format!(
                "-o {}: render writes a PNG; name it .png, and use --exr FILE for OpenEXR",
                output.display()
            )));
        }
    }
    let outputs = [
        Some(&output),
        args.exr.as_ref(),
        common.stats.as_ref(),
        common.checkpoint.as_ref(),
    ];
    check_outputs(outputs.into_iter().flatten())?;
    let size = ImageSize {
        width: args.width,
        height: args.height,
    };
    let look_of = |scene: &Scene| {
        args.look
            .map_or_else(|| Look::default_for(scene), Look::from)
    };
    // The image in floats, its 8-bit copy and the encoded PNG (or EXR) buffer; the smooth
    // look adds its BVH (two nodes of 56 bytes a leaf, 80-byte traced triangles).
    let image_bytes = |scene: &Scene| -> anyhow::Result<u64> {
        if args.look == Some(LookArg::Smooth) && Look::default_for(scene) != Look::Smooth {
            return Err(input(format!(
                "--look smooth: {} has voxel solids, which have no triangles to trace; \
                 use --look voxels",
                scene.name
            )));
        }
        let (w, h) = size.size(&scene.camera);
        let image = w as u64 * h as u64 * (12 + 3 + if args.exr.is_some() { 12 } else { 3 });
        let bvh = match look_of(scene) {
            Look::Smooth => scene.triangles.len() as u64 * (80 + 4 + 56),
            Look::Voxels => 0,
        };
        Ok(image + bvh)
    };

    with_threads(common.threads, || {
        let start = Instant::now();
        let solved = solve_scene(common, start, &image_bytes)?;
        if !crate::leads() {
            return Ok(());
        }
        // All outputs or none: a failing second file must not leave the first.
        voxrad::base::files::write_group(|| {
            let mut scale = None;
            let image = if args.false_color {
                let fc_options = FalseColourOptions {
                    scale_max: args.scale_max,
                    log: args.log_scale,
                };
                let (irradiance, fc) = solved.false_colour(None, &size, &fc_options);
                voxrad::output::image_files::write_png_rgb8(&output, fc.width, fc.height, &fc.rgb)?;
                scale = Some(FalseColourScale {
                    min: fc.scale_min,
                    max: fc.scale_max,
                    scale: if fc.log { "log" } else { "linear" },
                });
                irradiance
            } else {
                let options = ImageOptions {
                    size,
                    look: look_of(solved.scene()),
                    samples: args.samples,
                    background: args.background.unwrap_or_default(),
                };
                let image = solved.render(None, &options);
                voxrad::output::image_files::write_png(&output, &image, &display(common))?;
                image
            };
            let mut wrote = vec![&output];
            if let Some(exr) = &args.exr {
                voxrad::output::image_files::write_exr(exr, &image)?;
                wrote.push(exr);
            }
            finish(common, &solved, start, &wrote, scale)
        })
    })
}

pub(crate) fn solve(args: &SolveArgs) -> anyhow::Result<()> {
    let common = &args.common;
    common.validate()?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&common.scene, "ply"));
    // Formats and paths are checked before any work: a typo must not cost a solve.
    let format = VoxelFormat::from_path(&output)?;
    if args.ascii && format != VoxelFormat::Ply {
        return Err(input(format!(
            "--ascii: only for PLY output, not {}",
            output.display()
        )));
    }
    if let Some(mesh) = &args.baked_mesh {
        MeshFormat::from_path(mesh)?;
    }
    // The arrays' files, checked like any other output.
    let npy_files: Vec<PathBuf> = match &args.npy {
        Some(dir) => {
            voxrad::output::npy::check_npy_dir(dir)?;
            voxrad::output::npy::NPY_FILES
                .iter()
                .map(|f| dir.join(f))
                .collect()
        }
        None => Vec::new(),
    };
    // Probes are read before the solve: a bad file must not cost one.
    let probes = match &args.probes {
        Some(path) => voxrad::output::probe::read_probes(path)?,
        None => Vec::new(),
    };
    // The lightmaps' folder, checked like the arrays'; its files depend on the scene's
    // meshes, but its GLB's name is known.
    let lightmap_glb = match &args.lightmap {
        Some(dir) => {
            voxrad::output::npy::check_npy_dir(dir)?;
            Some(dir.join(voxrad::output::lightmap::GLB_NAME))
        }
        None => None,
    };
    let lightmap_options = voxrad::output::lightmap::LightmapOptions {
        size: args.lightmap_size,
        quantity: args.lightmap_quantity.into(),
    };
    let outputs = [
        Some(&output),
        args.baked_mesh.as_ref(),
        lightmap_glb.as_ref(),
        common.stats.as_ref(),
        common.checkpoint.as_ref(),
        args.probes_out.as_ref(),
    ];
    check_outputs(outputs.into_iter().flatten().chain(&npy_files))?;
    // Beyond the solve: the PLY and the arrays are streamed from the solution; a glTF
    // mesh holds about two faces of four 48-byte vertices a voxel, a baked mesh about
    // one welded vertex (and its share of the weld table) per voxel of its surface.
    let extra_bytes = |scene: &Scene| -> anyhow::Result<u64> {
        if args.baked_mesh.is_some() && scene.triangles.is_empty() {
            return Err(input(format!(
                "--baked-mesh: {} has no triangles to bake (only voxel solids)",
                scene.name
            )));
        }
        // A lightmap holds about 100 bytes a texel while it is baked and encoded.
        let lightmaps = match &args.lightmap {
            Some(_) if scene.mesh_parts.is_empty() => {
                return Err(input(format!(
                    "--lightmap: {} has no mesh objects to bake lightmaps on (quads, boxes \
                     and voxel solids have no texture coordinates; use --baked-mesh for \
                     vertex colours)",
                    scene.name
                )));
            }
            Some(_) => (scene.mesh_parts.len() as u64)
                .saturating_mul(u64::from(args.lightmap_size).pow(2))
                .saturating_mul(100),
            None => 0,
        };
        let per_voxel = match format {
            VoxelFormat::Glb | VoxelFormat::Gltf => 600,
            VoxelFormat::Ply | VoxelFormat::Vox => 0,
        } + if args.baked_mesh.is_some() { 200 } else { 0 };
        if per_voxel == 0 {
            return Ok(lightmaps);
        }
        let voxels = voxrad::voxels::estimate::estimate_voxels(scene, scene.settings.resolution)?;
        Ok(voxels.saturating_mul(per_voxel).saturating_add(lightmaps))
    };

    with_threads(common.threads, || {
        let start = Instant::now();
        let solved = solve_scene(common, start, &extra_bytes)?;
        if !crate::leads() {
            return Ok(());
        }
        // All outputs or none: a failing third file must not leave the first two.
        voxrad::base::files::write_group(|| {
            let display = display(common);
            solved.write_voxels(&output, args.ascii, &display)?;
            let mut wrote = vec![&output];
            if let Some(path) = &args.baked_mesh {
                let (unmatched, vertices) = solved.write_baked_mesh(path, &display)?;
                if unmatched > 0 && !common.quiet {
                    eprintln!(
                        "warning: {path}: {unmatched} of {vertices} vertices found no voxel of their surface and are black",
                        path = path.display()
                    );
                }
                wrote.push(path);
            }
            if let Some(dir) = &args.npy {
                solved.write_npy(dir)?;
                wrote.push(dir);
            }
            if let Some(dir) = &args.lightmap {
                let notes = solved.write_lightmaps(dir, &lightmap_options, &display)?;
                if !common.quiet {
                    for note in notes {
                        eprintln!("warning: --lightmap: {note}");
                    }
                }
                wrote.push(dir);
            }
            if let Some(path) = &args.probes_out {
                let values = solved.probes(&probes);
                let missed = values.iter().filter(|v| v.is_none()).count();
                if missed > 0 && !common.quiet {
                    eprintln!(
                        "warning: {}: {missed} of {} probes found no surface facing their normal within a voxel (null)",
                        path.display(),
                        probes.len()
                    );
                }
                voxrad::output::probe::write_probe_values(path, &probes, &values)?;
                wrote.push(path);
            }
            finish(common, &solved, start, &wrote, None)
        })
    })
}

/// `--width` and `--height`, when given, between 1 and the image side limit: checked
/// before any work, and so that no size from the command line allocates without bound.
pub(crate) fn check_image_size(width: Option<u32>, height: Option<u32>) -> anyhow::Result<()> {
    positive("--width", width)?;
    positive("--height", height)?;
    for (flag, value) in [("--width", width), ("--height", height)] {
        if value.is_some_and(|v| v > voxrad::base::limits::MAX_IMAGE_SIDE) {
            return Err(input(format!(
                "{flag}: must be at most {}",
                voxrad::base::limits::MAX_IMAGE_SIDE
            )));
        }
    }
    Ok(())
}

/// Write the stats file if asked for, and print the summary line unless quiet.
fn finish(
    common: &Common,
    solved: &Solved,
    start: Instant,
    wrote: &[&PathBuf],
    false_colour: Option<FalseColourScale>,
) -> anyhow::Result<()> {
    let total = start.elapsed().as_secs_f64();
    if let Some(path) = &common.stats {
        #[allow(unused_mut)] // set in cluster mode only
        let mut stats = solved.stats(total, false_colour);
        #[cfg(feature = "mpi")]
        {
            stats.cluster = crate::cluster::stats();
        }
        voxrad::output::stats::write_stats(path, &stats)?;
    }
    if !common.quiet {
        let files = wrote
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let resumed = solved
            .resumed_at()
            .map(|k| format!(" (resumed at bounce {k})"))
            .unwrap_or_default();
        // The scale a false-colour image used, so its colours can be read as values.
        let scale = false_colour
            .map(|s| format!("; false colour {} {} to {} W/m²", s.scale, s.min, s.max))
            .unwrap_or_default();
        let (seconds, solution) = (solved.seconds(), solved.solution());
        #[cfg(feature = "mpi")]
        let resumed = match crate::cluster::stats() {
            Some(c) => format!("{resumed} on {} ranks", c.ranks),
            None => resumed,
        };
        eprintln!(
            "{}: {} voxels, {} directions, {} bounces{resumed}; voxelize {:.2} s, solve {:.2} s, total {:.2} s{scale}; wrote {files}",
            solved.scene().name,
            solved.voxels().len(),
            solution.directions(),
            solution.bounces(),
            seconds.voxelize,
            seconds.solve,
            total,
        );
    }
    Ok(())
}

/// Run `work` on a pool of `threads` threads (all cores when `None`).
pub(crate) fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> anyhow::Result<T> + Send,
) -> anyhow::Result<T> {
    // The library's pool, with the command's own error type through it.
    let mut result = None;
    voxrad::pipeline::with_threads(threads, || {
        result = Some(work());
        Ok(())
    })?;
    result.expect("the pool ran the work")
}

/// Fail before any work when an output cannot be written, or when two outputs name one
/// file (one would silently replace the other): a long solve should not end in an error
/// the user could have been told about at once.
pub(crate) fn check_outputs<'a>(
    paths: impl IntoIterator<Item = &'a PathBuf>,
) -> anyhow::Result<()> {
    // Only rank 0 of a cluster writes; the others' probes would race for the same files.
    if !crate::leads() {
        return Ok(());
    }
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    for path in paths {
        // A folder the run will create (--npy) is probed at its parent.
        let probe = if path
            .parent()
            .is_some_and(|d| !d.as_os_str().is_empty() && !d.exists())
        {
            path.parent().unwrap()
        } else {
            path.as_path()
        };
        voxrad::base::files::check_writable(probe)?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let same = std::fs::canonicalize(dir)
            .unwrap_or_else(|_| dir.to_path_buf())
            .join(path.file_name().unwrap_or_default());
        if let Some((_, first)) = seen.iter().find(|(p, _)| *p == same) {
            return Err(input(format!(
                "{} and {}: two outputs name the same file",
                first.display(),
                path.display()
            )));
        }
        seen.push((same, path));
    }
    Ok(())
}

/// `<scene stem>.<ext>` in the current directory: `cornell` gives `cornell.png`,
/// `rooms/hall.toml` gives `hall.png`.
fn default_output(scene: &str, ext: &str) -> PathBuf {
    let stem = Path::new(scene)
        .file_stem()
        .map_or("out".into(), |s| s.to_string_lossy());
    PathBuf::from(format!("{stem}.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_outputs() {
        assert_eq!(
            default_output("cornell", "png"),
            PathBuf::from("cornell.png")
        );
        assert_eq!(
            default_output("rooms/hall.toml", "ply"),
            PathBuf::from("hall.ply")
        );
    }
}
