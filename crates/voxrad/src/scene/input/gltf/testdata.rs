//! Small glTF files built in memory, for tests here and in the scene compiler.

use serde_json::{Value, json};

/// A 2 x 2 PNG: left column white, right column black.
pub fn png() -> Vec<u8> {
    let px = [255, 255, 255, 0, 0, 0, 255, 255, 255, 0, 0, 0];
    let img = image::RgbImage::from_raw(2, 2, px.to_vec()).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The binary buffer: a unit quad's positions (0), texture coordinates (48),
/// u16 indices (80), then the PNG (92).
pub fn bin() -> Vec<u8> {
    let mut b = Vec::new();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        p.iter().for_each(|x| b.extend(x.to_le_bytes()));
    }
    for t in [[0f32, 0.], [1., 0.], [1., 1.], [0., 1.]] {
        t.iter().for_each(|x| b.extend(x.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        b.extend(i.to_le_bytes());
    }
    b.extend(png());
    b
}

/// The document: a parent node with a translation matrix (10, 0, 0) above a
/// child scaled by 2 holding the quad; a textured, emissive, double-sided
/// material. `buffer_uri` none means the GLB chunk; `image_uri` none means the
/// PNG in the buffer.
pub fn doc(buffer_uri: Option<&str>, image_uri: Option<&str>, buffer_len: usize) -> Value {
    let png_len = png().len();
    let mut buffer = json!({ "byteLength": buffer_len });
    if let Some(u) = buffer_uri {
        buffer["uri"] = json!(u);
    }
    let image = match image_uri {
        Some(u) => json!({ "uri": u }),
        None => json!({ "bufferView": 3, "mimeType": "image/png" }),
    };
    json!({
        "asset": { "version": "2.0" },
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [
            { "children": [1],
              "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 10,0,0,1] },
            { "mesh": 0, "scale": [2, 2, 2] }
        ],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "TEXCOORD_0": 1 },
            "indices": 2, "material": 0 }] }],
        "materials": [{
            "name": "glow",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.5, 1, 1, 1],
                "baseColorTexture": { "index": 0 } },
            "emissiveFactor": [1, 0.5, 0],
            "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 4 } },
            "doubleSided": true }],
        "textures": [{ "source": 0, "sampler": 0 }],
        "samplers": [{ "wrapS": 33071, "wrapT": 33071 }],
        "images": [image],
        "buffers": [buffer],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 80, "byteLength": 12 },
            { "buffer": 0, "byteOffset": 92, "byteLength": png_len }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [0, 0, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR" }
        ]
    })
}

/// A GLB of `doc` with `bin` as its binary chunk.
pub fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    for x in [2, total as u32, json.len() as u32, 0x4E4F_534A] {
        out.extend(x.to_le_bytes());
    }
    out.extend(json);
    for x in [bin.len() as u32, 0x004E_4942] {
        out.extend(x.to_le_bytes());
    }
    out.extend(bin);
    out
}

/// The whole thing as one GLB.
pub fn quad_glb() -> Vec<u8> {
    let bin = bin();
    glb(&doc(None, None, bin.len()), &bin)
}
