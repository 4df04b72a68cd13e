//! The glTF reader against small files, good and hostile.

use super::testdata::*;
use base64::Engine as _;
use glam::DVec3;

use super::*;

fn err(bytes: &[u8], folder: Option<&Path>) -> String {
    let e = parse(bytes, folder, "t.glb").unwrap_err();
    assert!(e.is_input(), "{e:?}");
    let msg = e.to_string();
    assert!(msg.starts_with("t.glb: "), "{msg}");
    assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
    assert!(!msg.contains('\n'), "{msg}");
    msg
}

fn check_quad(m: &MeshData) {
    assert_eq!(m.triangles.len(), 2);
    let v = m.triangles[0].vertices;
    assert_eq!(
        v,
        [[10., 0., 0.], [12., 0., 0.], [12., 2., 0.]].map(DVec3::from_array)
    );
    assert!(m.triangles.iter().all(|t| t.two_sided));
    // Emission is pi x factor x strength.
    let pi = std::f64::consts::PI;
    for t in &m.triangles {
        let mat = &m.materials[t.material.unwrap() as usize];
        assert_eq!(mat.emission, [4.0 * pi, 2.0 * pi, 0.0].map(|x| x as f32));
        assert!(mat.name.starts_with("t.glb#glow#"), "{}", mat.name);
    }
    // The texture is white left, black right: each triangle averages the part
    // it covers, and the two halves make up the whole.
    let refl = |k: usize| m.materials[m.triangles[k].material.unwrap() as usize].reflectance;
    let (a, b) = (refl(0), refl(1));
    assert!(0.0 < a[1] && a[1] < b[1] && b[1] < 1.0, "{a:?} {b:?}");
    assert!((a[1] + b[1] - 1.0).abs() <= 2.0 / 255.0, "{a:?} {b:?}");
    assert!((a[0] - 0.5 * a[1]).abs() <= 1.0 / 255.0, "{a:?}");
    assert_eq!(a[1], a[2]);
    // One part, named after the material, laid out on TEXCOORD_0 (no TEXCOORD_1):
    // corners 0, 1, 2 of the quad.
    assert_eq!(m.parts, ["glow"]);
    assert!(m.triangles.iter().all(|t| t.part == 0));
    assert_eq!(
        m.triangles[0].uv,
        Some([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    );
}

#[test]
fn glb_quad_with_texture_transforms_and_emission() {
    let m = parse(&quad_glb(), None, "t.glb").unwrap();
    check_quad(&m);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}

#[test]
fn gltf_with_external_and_data_uris() {
    let dir = tempfile::tempdir().unwrap();
    let bin = bin();
    std::fs::write(dir.path().join("quad data.bin"), &bin).unwrap();
    std::fs::write(dir.path().join("tex.png"), png()).unwrap();
    let doc = doc(Some("quad%20data.bin"), Some("./tex.png"), bin.len());
    let m = parse(doc.to_string().as_bytes(), Some(dir.path()), "t.glb").unwrap();
    check_quad(&m);
    // Embedded as base64 data URIs, no folder needed.
    // Unpadded, as some writers leave it; padded is read too.
    let b64 = |b: &[u8]| base64::engine::general_purpose::STANDARD_NO_PAD.encode(b);
    assert_eq!(
        super::uri::BASE64.decode(b64(b"hello!?")).unwrap(),
        b"hello!?"
    );
    assert_eq!(
        super::uri::BASE64.decode("aGVsbG8hPw==").unwrap(),
        b"hello!?"
    );
    let uri = format!("data:application/octet-stream;base64,{}", b64(&bin));
    let m = parse(doc_with(&uri, bin.len()).as_bytes(), None, "t.glb").unwrap();
    check_quad(&m);
}

fn doc_with(buffer_uri: &str, len: usize) -> String {
    doc(Some(buffer_uri), None, len).to_string()
}

#[test]
fn refuses_uris_outside_the_folder() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("model");
    std::fs::create_dir(&dir).unwrap();
    let bin = bin();
    std::fs::write(root.path().join("secret.bin"), &bin).unwrap();
    let abs = root.path().join("secret.bin").display().to_string();
    for uri in [
        "../secret.bin",
        "sub/../../secret.bin",
        &abs,
        "file:///etc/passwd",
        "%2e%2e/secret.bin",
    ] {
        let msg = err(doc_with(uri, bin.len()).as_bytes(), Some(&dir));
        assert!(msg.contains("buffer 0: URI"), "{msg}");
        assert!(msg.contains("outside") || msg.contains("absolute"), "{msg}");
    }
    // A symlink inside the folder that leads outside it.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(root.path().join("secret.bin"), dir.join("link.bin")).unwrap();
        let msg = err(doc_with("link.bin", bin.len()).as_bytes(), Some(&dir));
        assert!(msg.contains("outside"), "{msg}");
    }
    // Parsed from memory, nothing external is read.
    std::fs::write(dir.join("ok.bin"), &bin).unwrap();
    assert!(
        parse(
            doc_with("ok.bin", bin.len()).as_bytes(),
            Some(&dir),
            "t.glb"
        )
        .is_ok()
    );
    err(doc_with("ok.bin", bin.len()).as_bytes(), None);
}

#[test]
fn refuses_hostile_files() {
    let good = quad_glb();
    for cut in (0..good.len()).step_by(5) {
        err(&good[..cut], None);
    }
    err(b"glTF\x02\x00\x00\x00garbage", None);
    err(b"{\"asset\": 12}", None);
    err(b"\xff\xfe\x00", None);
    // A buffer shorter than its byteLength, in the GLB and in a file; a lying
    // size must not be allocated.
    let bin = bin();
    for len in [bin.len() + 4096, 1 << 40] {
        let msg = err(&glb(&doc(None, None, len), &bin), None);
        assert!(
            msg.contains("byteLength") || msg.contains("buffer"),
            "{msg}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("short.bin"), &bin[..40]).unwrap();
    let msg = err(
        doc_with("short.bin", bin.len()).as_bytes(),
        Some(dir.path()),
    );
    assert!(msg.contains("fewer than its byteLength"), "{msg}");
    // Non-finite positions.
    for bad in [f32::NAN, f32::INFINITY] {
        let mut b = bin.clone();
        b[16..20].copy_from_slice(&bad.to_le_bytes());
        let msg = err(&glb(&doc(None, None, b.len()), &b), None);
        assert!(msg.contains("vertex 1 is not finite"), "{msg}");
    }
    // An index past the vertices.
    let mut b = bin.clone();
    b[84..86].copy_from_slice(&9u16.to_le_bytes());
    let msg = err(&glb(&doc(None, None, b.len()), &b), None);
    assert!(msg.contains("index 2 is 9"), "{msg}");
    // An accessor running past its view.
    let mut d = doc(None, None, bin.len());
    d["accessors"][2]["count"] = serde_json::json!(600);
    err(&glb(&d, &bin), None);
    // A node cycle.
    let mut d = doc(None, None, bin.len());
    d["nodes"][1]["children"] = serde_json::json!([0]);
    err(&glb(&d, &bin), None);
    // A texture that is not an image.
    let mut b = bin.clone();
    b[92..100].copy_from_slice(b"notapng!");
    let msg = err(&glb(&doc(None, None, b.len()), &b), None);
    assert!(msg.contains("image 0"), "{msg}");
}

#[test]
fn corrupted_bytes_never_panic() {
    // Deterministic byte flips of a good GLB: any outcome but a panic.
    let good = quad_glb();
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for _ in 0..20_000 {
        let mut b = good.clone();
        for _ in 0..1 + (x % 4) {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let at = (x % b.len() as u64) as usize;
            if b[at].is_ascii_digit() && !x.is_multiple_of(8) {
                // Mostly keep the JSON valid, to reach the checks behind it.
                b[at] = b'0' + ((x >> 32) % 10) as u8;
            } else if x.is_multiple_of(3) {
                b[at] = (x >> 32) as u8;
            }
        }
        if let Err(e) = parse(&b, None, "t.glb") {
            let msg = e.to_string();
            assert!(e.is_input() && msg.starts_with("t.glb: "), "{msg}");
            assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
        }
    }
}

#[test]
fn strips_fans_and_skipped_modes() {
    let bin = bin();
    for (mode, n, warned) in [(5, 2, false), (6, 2, false), (1, 0, true)] {
        let mut d = doc(None, None, bin.len());
        d["meshes"][0]["primitives"][0]["mode"] = serde_json::json!(mode);
        d["meshes"][0]["primitives"][0]["indices"] = serde_json::Value::Null;
        let m = parse(&glb(&d, &bin), None, "t.glb").unwrap();
        assert_eq!(m.triangles.len(), n, "mode {mode}");
        assert_eq!(!m.warnings.is_empty(), warned);
        if mode == 6 {
            // The fan around vertex 0 is the quad, facing +z.
            assert_eq!(m.triangles[1].vertices[2], DVec3::new(10.0, 2.0, 0.0));
        }
    }
    // A mirroring transform keeps the front side where the file had it.
    let mut d = doc(None, None, bin.len());
    d["nodes"][1]["scale"] = serde_json::json!([-2, 2, 2]);
    let m = parse(&glb(&d, &bin), None, "t.glb").unwrap();
    let t = m.triangles[0].vertices;
    assert!((t[1] - t[0]).cross(t[2] - t[0]).z > 0.0);
    // No material: the scene has to give one.
    let mut d = doc(None, None, bin.len());
    d["meshes"][0]["primitives"][0]["material"] = serde_json::Value::Null;
    let m = parse(&glb(&d, &bin), None, "t.glb").unwrap();
    assert!(m.triangles.iter().all(|t| t.material.is_none()) && m.no_material.is_some());
}
