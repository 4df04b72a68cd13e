//! `voxrad relight`: the outputs of a solve kept with its light groups in a checkpoint,
//! with the groups scaled, tinted or off, through the library's `pipeline::relight`. No
//! sweep and no shadow ray of the solve: only what an image's own pixels need.

use std::path::PathBuf;
use std::time::Instant;

use voxrad::output::formats::VoxelFormat;
use voxrad::output::image::ImageSize;
use voxrad::output::render::{ImageOptions, Look};
use voxrad::pipeline::{Hooks, Relight};
use voxrad::scene::Scene;

use crate::args::RelightArgs;
use crate::commands::{check_image_size, check_outputs, display, request, with_threads};
use crate::input;

/// What one `-o` file is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Output {
    Png,
    Exr,
    Voxels(VoxelFormat),
}

impl Output {
    fn of(path: &std::path::Path) -> anyhow::Result<Output> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        Ok(match ext.as_deref() {
            Some("png") => Output::Png,
            Some("exr") => Output::Exr,
            _ => Output::Voxels(VoxelFormat::from_path(path).map_err(|_| {
                input(format!(
                    "{}: unknown output format: use .png, .exr, .ply, .vox, .glb or .gltf",
                    path.display()
                ))
            })?),
        })
    }
}

pub(crate) fn relight(args: &RelightArgs) -> anyhow::Result<()> {
    let common = &args.common;
    common.validate()?;
    let Some(state) = &args.state else {
        return Err(input(
            "relight: no checkpoint given: voxrad relight SCENE CHECKPOINT -o FILE",
        ));
    };
    if !state.is_file() {
        return Err(input(format!(
            "{}: no such checkpoint file",
            state.display()
        )));
    }
    for (flag, given) in [
        ("--checkpoint", common.checkpoint.is_some()),
        ("--resume", common.resume.is_some()),
        ("--tolerance", common.tolerance.is_some()),
        ("--remainder", common.remainder),
        ("--ao", common.ao),
    ] {
        if given {
            return Err(input(format!(
                "{flag}: not for relight, which takes the checkpoint's bounces as they are"
            )));
        }
    }
    check_image_size(args.width, args.height)?;
    let outputs: Vec<(PathBuf, Output)> = args
        .output
        .iter()
        .map(|p| Output::of(p).map(|o| (p.clone(), o)))
        .collect::<anyhow::Result<_>>()?;
    let ply = Output::Voxels(VoxelFormat::Ply);
    if args.ascii && !outputs.iter().any(|(_, o)| *o == ply) {
        return Err(input("--ascii: only for PLY output"));
    }
    check_outputs(args.output.iter().chain(&common.stats))?;
    let changes = args
        .scale
        .iter()
        .map(|(g, f)| (g, [*f; 3]))
        .chain(args.tint.iter().map(|(g, t)| (g, *t)))
        .chain(args.off.iter().map(|g| (g, [0.0; 3])))
        .fold(Relight::new(), |r, (g, f)| r.tint(g, f));

    with_threads(common.threads, || {
        let start = Instant::now();
        let request = request(common);
        let scene = request.load(&common.scene)?;
        let solved = voxrad::pipeline::relight(scene, &request, state, &changes, Hooks::default())?;
        let size = ImageSize {
            width: args.width,
            height: args.height,
        };
        let look = |scene: &Scene| {
            args.look
                .map_or_else(|| Look::default_for(scene), Look::from)
        };
        let display = display(common);
        voxrad::base::files::write_group(|| {
            let mut image = None;
            for (path, output) in &outputs {
                match output {
                    Output::Png | Output::Exr => {
                        let image = image.get_or_insert_with(|| {
                            let options = ImageOptions {
                                size,
                                look: look(solved.scene()),
                                samples: args.samples,
                                background: args.background.unwrap_or_default(),
                            };
                            solved.render(None, &options)
                        });
                        match output {
                            Output::Png => {
                                voxrad::output::image_files::write_png(path, image, &display)?
                            }
                            _ => voxrad::output::image_files::write_exr(path, image)?,
                        }
                    }
                    Output::Voxels(_) => solved.write_voxels(path, args.ascii, &display)?,
                }
            }
            let total = start.elapsed().as_secs_f64();
            if let Some(path) = &common.stats {
                voxrad::output::stats::write_stats(path, &solved.stats(total, None))?;
            }
            if !common.quiet {
                let files: Vec<String> = args
                    .output
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect();
                eprintln!(
                    "{}: relit {} voxels of {} bounces from {}; {:.2} s; wrote {}",
                    solved.scene().name,
                    solved.voxels().len(),
                    solved.solution().bounces(),
                    state.display(),
                    total,
                    files.join(", ")
                );
            }
            Ok(())
        })
    })
}
