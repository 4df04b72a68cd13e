//! Every output of a solved scene: the lit voxels in each format, the baked mesh, the
//! arrays, images, probes and statistics.

use std::path::Path;

use crate::base::error::{Error, Result};
use crate::base::memory::peak_rss_bytes;
use crate::output::arrays::{DenseGrid, SideArrays, SideField};
use crate::output::baked_mesh::{bake_mesh, write_baked_mesh};
use crate::output::display::Display;
use crate::output::falsecolour::{FalseColourImage, FalseColourOptions, false_colour};
use crate::output::formats::VoxelFormat;
use crate::output::gltf::{GltfKind, write_gltf};
use crate::output::image::{Image, ImageSize};
use crate::output::lightmap::{
    Lightmap, LightmapOptions, bake_lightmaps, lay_out, write_lightmaps,
};
use crate::output::npy::write_npy;
use crate::output::ply::write_ply;
use crate::output::probe::{Probe, ProbeValue, probe_values};
use crate::output::render::{ImageOptions, render_image};
use crate::output::stats::{FalseColourScale, Seconds, Stats};
use crate::output::vox::write_vox;
use crate::output::voxel_look::render_irradiance;
use crate::pipeline::Solved;
use crate::scene::Camera;

impl Solved {
    /// Write the lit voxels to `path`, in the format its extension names: `.ply` (a
    /// point cloud, ASCII with `ascii`), `.vox` (MagicaVoxel, lit palette), `.glb` or
    /// `.gltf` (the voxel faces with vertex colours); colours through `display`.
    pub fn write_voxels(&self, path: &Path, ascii: bool, display: &Display) -> Result<()> {
        let format = VoxelFormat::from_path(path)?;
        if ascii && format != VoxelFormat::Ply {
            return Err(Error::input(format!(
                "--ascii: only for PLY output, not {}",
                path.display()
            )));
        }
        let (voxels, solution) = (&self.voxels, &self.solution);
        match format {
            VoxelFormat::Ply => write_ply(path, voxels, solution, ascii, display),
            VoxelFormat::Vox => write_vox(path, voxels, solution, display),
            VoxelFormat::Glb => write_gltf(path, voxels, solution, GltfKind::Glb, display),
            VoxelFormat::Gltf => write_gltf(path, voxels, solution, GltfKind::Json, display),
        }
    }

    /// Write the scene's own triangles, subdivided to about a voxel, with the radiosity
    /// baked into each vertex (`.ply`, `.glb` or `.gltf`). Returns how many vertices of
    /// how many found no voxel of their surface and are black.
    pub fn write_baked_mesh(&self, path: &Path, display: &Display) -> Result<(usize, usize)> {
        if self.scene.triangles.is_empty() {
            return Err(Error::input(format!(
                "--baked-mesh: {} has no triangles to bake (only voxel solids)",
                self.scene.name
            )));
        }
        let mesh = bake_mesh(&self.scene, &self.voxels, &self.solution, 1.0);
        write_baked_mesh(path, &mesh, display)?;
        Ok((mesh.unmatched, mesh.positions.len()))
    }

    /// A lightmap of every mesh part (see [`crate::output::lightmap`]), and what the run
    /// should tell: parts whose file coordinates could not be used, and texels that found
    /// no voxel of their surface.
    pub fn lightmaps(&self, options: &LightmapOptions) -> Result<(Vec<Lightmap>, Vec<String>)> {
        let (layouts, mut notes) = lay_out(&self.scene, options)?;
        let lightmaps = bake_lightmaps(
            &self.scene,
            &self.voxels,
            &self.solution,
            &layouts,
            options.quantity,
        );
        for l in lightmaps.iter().filter(|l| l.unmatched > 0) {
            notes.push(format!(
                "{}: {} texels found no voxel of their surface and took their neighbours' light",
                l.name, l.unmatched
            ));
        }
        Ok((lightmaps, notes))
    }

    /// Bake the lightmaps ([`Solved::lightmaps`]) and write them into `dir` (created if
    /// missing): per part `<stem>.exr` and `<stem>.png`, and `lightmaps.glb` showing them
    /// (see [`write_lightmaps`]). Returns what the run should tell.
    pub fn write_lightmaps(
        &self,
        dir: &Path,
        options: &LightmapOptions,
        display: &Display,
    ) -> Result<Vec<String>> {
        let (lightmaps, notes) = self.lightmaps(options)?;
        write_lightmaps(dir, &self.scene, &lightmaps, display)?;
        Ok(notes)
    }

    /// Write the per-side arrays as NumPy files into `dir`.
    pub fn write_npy(&self, dir: &Path) -> Result<()> {
        write_npy(dir, &self.voxels, &self.solution)
    }

    /// The per-side arrays: positions, normals, radiosity, irradiance, voxel and side,
    /// material.
    pub fn arrays(&self) -> SideArrays {
        SideArrays::new(&self.voxels, &self.solution)
    }

    /// `field` of side `side` (0 front, 1 back) on the whole voxel grid, NaN where there
    /// is no surface (see [`DenseGrid`]).
    pub fn dense(&self, field: SideField, side: usize) -> Result<DenseGrid> {
        DenseGrid::new(&self.voxels, &self.solution, field, side)
    }

    /// The radiosity and irradiance at each probe, as the smooth render reconstructs them;
    /// `None` where no surface facing the probe's normal lies within a voxel of its point.
    pub fn probes(&self, probes: &[Probe]) -> Vec<Option<ProbeValue>> {
        probe_values(&self.scene, &self.voxels, &self.solution, probes)
    }

    /// An image of the lit scene from `camera` (the scene's when `None`), linear radiance.
    pub fn render(&self, camera: Option<&Camera>, options: &ImageOptions) -> Image {
        let camera = camera.unwrap_or(&self.scene.camera);
        render_image(&self.scene, &self.voxels, &self.solution, camera, options)
    }

    /// The irradiance each pixel sees (W/m², linear RGB) from `camera` (the scene's when
    /// `None`), and its false-colour picture with a colour bar.
    pub fn false_colour(
        &self,
        camera: Option<&Camera>,
        size: &ImageSize,
        options: &FalseColourOptions,
    ) -> (Image, FalseColourImage) {
        let camera = camera.unwrap_or(&self.scene.camera);
        let (irradiance, hit) = render_irradiance(&self.voxels, &self.solution, camera, size);
        let picture = false_colour(&irradiance, &hit, options);
        (irradiance, picture)
    }

    /// The run's statistics (`--stats`), its whole run having taken `total` seconds, with
    /// the scale of a false-colour image when one was drawn.
    pub fn stats(&self, total: f64, false_colour: Option<FalseColourScale>) -> Stats {
        Stats {
            voxels: self.voxels.len(),
            directions: self.solution.directions(),
            later_directions: self.solution.later_directions(),
            shadow_rays: self.solution.shadow_rays(),
            bounces: self.solution.bounces(),
            resolution: self.scene.settings.resolution,
            voxel_size: self.voxels.grid().voxel_size,
            seconds: Seconds {
                total,
                ..self.seconds
            },
            peak_rss_bytes: peak_rss_bytes(),
            estimated_bytes: self.estimated_bytes,
            bounce_flux: self.solution.bounce_flux().to_vec(),
            bounce_residual: self.solution.bounce_residuals(),
            remainder: self.solution.remainder(),
            fast_tier_share: self.solution.fast_tier_share(),
            power: Some(self.solution.power_balance(&self.voxels)),
            false_colour,
            cluster: None,
        }
    }
}
