//! `[[objects]]`: the fields each type allows, and quads, triangles and boxes.

use std::collections::HashMap;

use glam::DVec3;
use toml::Spanned;

use super::schema::RawObject;
use super::source::Src;
use crate::base::error::Result;
use crate::geom::triangle::is_degenerate;
use crate::scene::model::Scene;

impl Src<'_> {
    pub(super) fn object(
        &self,
        i: usize,
        object: &Spanned<RawObject>,
        by_name: &HashMap<String, u32>,
        names: &mut HashMap<String, u32>,
        scene: &mut Scene,
    ) -> Result<()> {
        let o = object.get_ref();
        let field = |f: &str| format!("objects[{i}].{f}");
        let kind = o.kind.get_ref().as_str();
        let allowed: &[&str] = match kind {
            "quad" | "triangle" => &["vertices", "material", "two_sided"],
            "box" => &["min", "max", "material"],
            "mesh" => &["path", "material", "two_sided", "scale", "translate"],
            "vox" => &["path", "material", "voxel_size", "translate", "frame"],
            "volume" => &["path", "voxel_size", "translate", "labels", "dims", "dtype"],
            other => {
                return Err(self.err(
                    o.kind.span(),
                    &field("type"),
                    format!(
                        "unknown object type {other:?} (expected quad, triangle, box, mesh, vox \
                         or volume)"
                    ),
                ));
            }
        };
        for (name, span) in o.present() {
            if !allowed.contains(&name) {
                return Err(self.err(span, &field(name), format!("not a field of a {kind}")));
            }
        }
        let material = match &o.material {
            Some(m) => Some(*by_name.get(m.get_ref()).ok_or_else(|| {
                self.err(
                    m.span(),
                    &field("material"),
                    format!("unknown material {:?}", m.get_ref()),
                )
            })?),
            None => None,
        };
        let two_sided = o.two_sided.as_ref().is_some_and(|b| *b.get_ref());
        // Required fields are reported at the object's `type` line.
        let missing = |f: &str, what: &str| self.err(o.kind.span(), &field(f), what);
        match kind {
            "quad" | "triangle" => {
                let material = material.ok_or_else(|| missing("material", "missing (required)"))?;
                let n = if kind == "quad" { 4 } else { 3 };
                let verts = o.vertices.as_ref().ok_or_else(|| {
                    missing("vertices", &format!("missing: a {kind} needs {n} vertices"))
                })?;
                if verts.get_ref().len() != n {
                    return Err(self.err(
                        verts.span(),
                        &field("vertices"),
                        format!("a {kind} needs {n} vertices, got {}", verts.get_ref().len()),
                    ));
                }
                let mut p = [DVec3::ZERO; 4];
                for (k, v) in verts.get_ref().iter().enumerate() {
                    p[k] = self.vec3(v, &format!("objects[{i}].vertices[{k}]"))?;
                }
                let bad = |m: &str| self.err(verts.span(), &field("vertices"), m);
                if n == 4 {
                    check_quad(&p).map_err(bad)?;
                    scene.add_quad(p, material, two_sided);
                } else {
                    let t = [p[0], p[1], p[2]];
                    if is_degenerate(&t) {
                        return Err(bad("degenerate triangle (zero area)"));
                    }
                    scene.add_triangle(t, material, two_sided);
                }
            }
            "box" => {
                let material = material.ok_or_else(|| missing("material", "missing (required)"))?;
                let (Some(lo), Some(hi)) = (&o.min, &o.max) else {
                    return Err(missing("min", "a box needs both `min` and `max`"));
                };
                let (min, max) = (self.vec3(lo, &field("min"))?, self.vec3(hi, &field("max"))?);
                if !min.cmplt(max).all() {
                    return Err(self.err(
                        hi.span(),
                        &field("max"),
                        "must be greater than `min` in every axis",
                    ));
                }
                scene.add_box(min, max, material);
            }
            "vox" | "volume" => self.solid(i, o, material, by_name, scene)?,
            _ => self.mesh(i, o, material, names, scene)?,
        }
        Ok(())
    }
}

/// A quad must be planar (to 1e-6 of its size), non-degenerate and convex, so that
/// its two triangles tile it and face the same way.
fn check_quad(p: &[DVec3; 4]) -> std::result::Result<(), &'static str> {
    let t1 = [p[0], p[1], p[2]];
    let t2 = [p[0], p[2], p[3]];
    if is_degenerate(&t1) || is_degenerate(&t2) {
        return Err("degenerate quad (zero area, or repeated or collinear vertices)");
    }
    let size = (p[2] - p[0]).length().max((p[3] - p[1]).length());
    let n1 = (p[1] - p[0]).cross(p[2] - p[0]);
    let n2 = (p[2] - p[0]).cross(p[3] - p[0]);
    let off_plane = (p[3] - p[0]).dot(n1.normalize()).abs();
    if off_plane.is_nan() || off_plane > 1e-6 * size {
        return Err("quad is not planar");
    }
    if n1.dot(n2) <= 0.0 {
        return Err("quad is not convex, or its vertices do not go around it in order");
    }
    Ok(())
}
