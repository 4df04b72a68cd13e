//! A scene's lightmaps to files: per part an OpenEXR of the linear quantity and a PNG of
//! its display colours, and one GLB of the parts' triangles that shows the PNGs.

use std::path::Path;

use crate::base::error::{Error, Result};
use crate::output::display::{Display, display_colour};
use crate::output::image::Image;
use crate::output::image_files::{write_exr, write_png_rgb8};
use crate::output::lightmap::gltf::write_lightmap_glb;
use crate::output::lightmap::map::Lightmap;
use crate::scene::Scene;

/// The GLB's name in the lightmap folder.
pub const GLB_NAME: &str = "lightmaps.glb";

/// Write `lightmaps` (of `scene`) into `dir`, created if missing: `<stem>.exr` (the
/// quantity, W/m², linear RGB), `<stem>.png` (its display colours: the quantity over pi
/// through `display`, sRGB) and [`GLB_NAME`] (see [`write_lightmap_glb`]), each written
/// atomically.
pub fn write_lightmaps(
    dir: &Path,
    scene: &Scene,
    lightmaps: &[Lightmap],
    display: &Display,
) -> Result<()> {
    crate::output::npy::check_npy_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    for lightmap in lightmaps {
        let image = Image {
            width: lightmap.width,
            height: lightmap.height,
            pixels: lightmap.texels.clone(),
            alpha: None,
        };
        write_exr(&dir.join(format!("{}.exr", lightmap.stem)), &image)?;
        let rgb: Vec<u8> = (lightmap.texels.iter())
            .flat_map(|&t| display_colour(t, display))
            .collect();
        let png = dir.join(format!("{}.png", lightmap.stem));
        write_png_rgb8(&png, lightmap.width, lightmap.height, &rgb)?;
    }
    write_lightmap_glb(&dir.join(GLB_NAME), scene, lightmaps)
}
