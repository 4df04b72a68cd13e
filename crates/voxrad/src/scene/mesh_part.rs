//! Which of a scene's triangles came from which part of a mesh file, with the texture
//! coordinates the file gave them: what lightmaps are baked on, one per part.

/// The triangles of one part of one mesh object (an OBJ material or group, a glTF
/// material, a whole PLY), in the order the file gave them.
///
/// Kept beside [`Scene::triangles`](crate::scene::Scene::triangles) rather than in each
/// triangle, so that a scene without mesh files carries nothing, and one whose files have
/// no texture coordinates carries one index per triangle.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshPart {
    /// `file#part` (`CornellBox-Original.obj#floor`), or `file` alone for a file of one
    /// part, for file names and messages.
    pub name: String,
    /// The scene object it came from, as `objects[i]` counts them.
    pub object: usize,
    /// Indices into the scene's triangles.
    pub triangles: Vec<u32>,
    /// Per triangle (index for index with `triangles`), its corners' texture coordinates
    /// in glTF's convention (origin at the top left of the image, `v` down); `None` when
    /// the file gives the part none.
    pub uvs: Option<Vec<[[f32; 2]; 3]>>,
}
