//! The mesh readers' public, bytes-level entry points (what the fuzz targets call):
//! hostile input gives an input error naming the file, on one line, and no panic.

use std::path::Path;

use voxrad::scene::input::{gltf, obj, ply};

fn assert_input(r: voxrad::Result<voxrad::scene::input::MeshData>, name: &str) -> String {
    let e = r.expect_err("hostile input was accepted");
    assert!(e.is_input(), "{e:?}");
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("{name}:")), "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
    assert!(!msg.contains("reader failed"), "a reader panicked: {msg}");
    msg
}

#[test]
fn ply_that_claims_two_billion_vertices_fails_fast() {
    let header = "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\n\
                  property float x\nproperty float y\nproperty float z\nelement face 0\n\
                  property list uchar int vertex_indices\nend_header\n";
    let msg = assert_input(ply::parse(header.as_bytes(), "big.ply"), "big.ply");
    assert!(msg.contains("declares more data"), "{msg}");
    let ascii = header.replace("binary_little_endian", "ascii");
    assert_input(ply::parse(ascii.as_bytes(), "big.ply"), "big.ply");
    assert_input(ply::parse(b"", "e.ply"), "e.ply");
}

#[test]
fn gltf_refuses_files_outside_its_folder() {
    let root = tempfile::tempdir().unwrap();
    let folder = root.path().join("m");
    std::fs::create_dir(&folder).unwrap();
    std::fs::write(root.path().join("secret.bin"), [0u8; 64]).unwrap();
    let doc = |uri: &str| {
        format!(r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":{uri:?},"byteLength":64}}]}}"#)
    };
    let abs = root.path().join("secret.bin").display().to_string();
    for uri in ["../secret.bin", abs.as_str()] {
        let msg = assert_input(
            gltf::parse(doc(uri).as_bytes(), Some(&folder), "m.gltf"),
            "m.gltf",
        );
        assert!(msg.contains("URI"), "{msg}");
    }
    // Inside the folder but shorter than declared.
    std::fs::write(folder.join("short.bin"), [0u8; 8]).unwrap();
    let msg = assert_input(
        gltf::parse(doc("short.bin").as_bytes(), Some(&folder), "m.gltf"),
        "m.gltf",
    );
    assert!(msg.contains("fewer than its byteLength"), "{msg}");
    assert_input(gltf::parse(b"glTF", None::<&Path>, "t.glb"), "t.glb");
}

#[test]
fn obj_from_memory() {
    let m = obj::parse(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj").unwrap();
    assert_eq!(m.triangles.len(), 1);
    let msg = assert_input(obj::parse(b"v 0 0 0\nf 1 2 9\n", "t.obj"), "t.obj");
    assert!(msg.contains("t.obj:2:"), "{msg}");
}
