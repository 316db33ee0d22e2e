//! The G1's link meshes for Foxglove's 3D panel. Foxglove draws a URDF only
//! from a URL, a file path on the viewer's machine or a ROS parameter/topic;
//! what it does draw from a recording alone is a `foxglove.SceneUpdate` whose
//! `ModelPrimitive`s embed the model bytes (`data`, base64 in JSON, with a
//! `media_type`; STL is `model/stl`). So the recorder reads the STL files once
//! (`bk-record --meshes DIR`: Unitree's `meshes/` folder, one `<link>.STL` per
//! URDF link) and writes them at the start of every file on
//! [`ROBOT_MESHES_TOPIC`]: one entity per body, frame-locked to that body's
//! frame in `/tf`, holding the meshes of the links rigidly attached to it at
//! their offsets. A player that seeks gets it as the topic's last message.

use base64::Engine;
use bk_trainer::model::Model;
use nalgebra::Isometry3;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The topic of the embedded meshes (`foxglove.SceneUpdate`).
pub const ROBOT_MESHES_TOPIC: &str = "/viz/robot_meshes";

/// One link's mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkMesh {
    /// The URDF link.
    pub link: String,
    /// The body (a frame in `/tf`) it is rigidly attached to.
    pub body: String,
    /// The link's frame in the body's frame.
    pub offset: Isometry3<f64>,
    /// Triangles in the file.
    pub triangles: u32,
    /// The STL file's bytes.
    pub stl: Vec<u8>,
}

/// The meshes found for a model's links.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotMeshes {
    /// The folder they were read from.
    pub dir: PathBuf,
    /// Each link with a mesh, in the model's frame order.
    pub meshes: Vec<LinkMesh>,
    /// Links without a mesh file in the folder.
    pub missing: Vec<String>,
}

/// Why meshes could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file is not an STL mesh.
    #[error("{path}: not an STL mesh: {reason}")]
    NotStl {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// The folder holds no mesh of any link.
    #[error(
        "{dir}: no mesh of any of the model's {links} links (expected files named <link>.STL, e.g. {example}.STL)"
    )]
    NoneFound {
        /// The folder.
        dir: PathBuf,
        /// Links looked for.
        links: usize,
        /// One of them.
        example: String,
    },
}

/// Checks that `bytes` are an STL mesh and counts its triangles: binary (an
/// 80-byte header, a triangle count n, then exactly 84 + 50·n bytes in all)
/// or ASCII (`solid …` with `facet` records).
pub fn check_stl(path: &Path, bytes: &[u8]) -> Result<u32, MeshError> {
    let bad = |reason: String| MeshError::NotStl {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
        if bytes.len() as u64 == 84 + 50 * n as u64 {
            return Ok(n);
        }
    }
    if bytes.starts_with(b"solid") {
        let text = String::from_utf8_lossy(bytes);
        let facets = text.matches("facet normal").count();
        if facets > 0 {
            return Ok(facets as u32);
        }
        return Err(bad(format!("an ASCII STL header with {facets} facets")));
    }
    let n = bytes
        .get(80..84)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    Err(bad(match n {
        Some(n) => format!(
            "{} bytes, where a binary STL of {n} triangles has 84 + 50 × {n} = {}",
            bytes.len(),
            84 + 50 * n as u64
        ),
        None => format!("{} bytes, shorter than an STL header (84)", bytes.len()),
    }))
}

/// Reads `<link>.STL` (or `.stl`) from `dir` for every link (frame) of
/// `model`. Links without a file are listed in [`RobotMeshes::missing`]; a
/// folder with none of them is an error, as is a file that is not STL.
pub fn load(model: &Model, dir: &Path) -> Result<RobotMeshes, MeshError> {
    std::fs::read_dir(dir).map_err(|source| MeshError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut meshes = Vec::new();
    let mut missing = Vec::new();
    for frame in &model.frames {
        let file = ["STL", "stl"]
            .iter()
            .map(|ext| dir.join(format!("{}.{ext}", frame.name)))
            .find(|p| p.is_file());
        let Some(path) = file else {
            missing.push(frame.name.clone());
            continue;
        };
        let stl = std::fs::read(&path).map_err(|source| MeshError::Io {
            path: path.clone(),
            source,
        })?;
        let triangles = check_stl(&path, &stl)?;
        meshes.push(LinkMesh {
            link: frame.name.clone(),
            body: model.bodies[frame.body].name.clone(),
            offset: frame.offset,
            triangles,
            stl,
        });
    }
    if meshes.is_empty() {
        return Err(MeshError::NoneFound {
            dir: dir.to_path_buf(),
            links: model.frames.len(),
            example: model
                .frames
                .first()
                .map_or("pelvis".into(), |f| f.name.clone()),
        });
    }
    Ok(RobotMeshes {
        dir: dir.to_path_buf(),
        meshes,
        missing,
    })
}

impl RobotMeshes {
    /// Bytes of all the meshes.
    pub fn bytes(&self) -> usize {
        self.meshes.iter().map(|m| m.stl.len()).sum()
    }

    /// The meshes as one `foxglove.SceneUpdate` (JSON) stamped `ns`: an
    /// entity per body, frame-locked, that never expires.
    pub fn scene_json(&self, ns: u64) -> Vec<u8> {
        let mut bodies: Vec<&str> = Vec::new();
        for m in &self.meshes {
            if !bodies.contains(&m.body.as_str()) {
                bodies.push(&m.body);
            }
        }
        let b64 = base64::engine::general_purpose::STANDARD;
        let entities: Vec<Value> = bodies
            .iter()
            .map(|body| {
                let models: Vec<Value> = self
                    .meshes
                    .iter()
                    .filter(|m| m.body == *body)
                    .map(|m| {
                        let t = m.offset.translation.vector;
                        let q = m.offset.rotation;
                        json!({
                            "pose": {"position": {"x": t.x, "y": t.y, "z": t.z},
                                     "orientation": {"x": q.i, "y": q.j, "z": q.k, "w": q.w}},
                            "scale": {"x": 1.0, "y": 1.0, "z": 1.0},
                            "color": {"r": 0.72, "g": 0.74, "b": 0.78, "a": 1.0},
                            "override_color": true,
                            "url": "",
                            "media_type": "model/stl",
                            "data": b64.encode(&m.stl),
                        })
                    })
                    .collect();
                let links: Vec<&str> = self
                    .meshes
                    .iter()
                    .filter(|m| m.body == *body)
                    .map(|m| m.link.as_str())
                    .collect();
                crate::channels::scene_entity(
                    ns,
                    body,
                    &format!("mesh:{body}"),
                    true,
                    json!({
                        "metadata": [{"key": "links", "value": links.join(", ")}],
                        "models": models,
                    }),
                )
            })
            .collect();
        serde_json::to_vec(&json!({"deletions": [], "entities": entities})).expect("serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_stl(triangles: u32) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&triangles.to_le_bytes());
        b.resize(84 + 50 * triangles as usize, 0);
        b
    }

    #[test]
    fn stl_files_are_checked_before_they_are_embedded() {
        let p = Path::new("m.STL");
        assert_eq!(check_stl(p, &binary_stl(3)).unwrap(), 3);
        assert_eq!(check_stl(p, &binary_stl(0)).unwrap(), 0);
        let mut cut = binary_stl(3);
        cut.pop();
        let e = check_stl(p, &cut).unwrap_err().to_string();
        assert_eq!(
            e,
            "m.STL: not an STL mesh: 233 bytes, where a binary STL of 3 triangles has 84 + 50 × 3 = 234"
        );
        let e = check_stl(p, b"GIF89a").unwrap_err().to_string();
        assert!(e.contains("shorter than an STL header"), "{e}");
        let ascii = b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n";
        assert_eq!(check_stl(p, ascii).unwrap(), 1);
    }

    #[test]
    fn every_link_with_a_file_is_embedded_on_its_body_frame() {
        let model = Model::builtin_g1();
        let dir = std::env::temp_dir().join(format!("bk-meshes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The pelvis and a link merged into it by a fixed joint, and a knee.
        let fixed = model
            .frames
            .iter()
            .find(|f| f.body == 0 && f.name != model.bodies[0].name)
            .unwrap()
            .name
            .clone();
        for (name, n) in [("pelvis", 2), (fixed.as_str(), 1), ("left_knee_link", 4)] {
            std::fs::write(dir.join(format!("{name}.STL")), binary_stl(n)).unwrap();
        }
        let m = load(&model, &dir).unwrap();
        assert_eq!(m.meshes.len(), 3);
        assert_eq!(m.missing.len(), model.frames.len() - 3);
        let merged = m.meshes.iter().find(|x| x.link == fixed).unwrap();
        assert_eq!(merged.body, "pelvis");
        let v: Value = serde_json::from_slice(&m.scene_json(1_500_000_000)).unwrap();
        let entities = v["entities"].as_array().unwrap();
        assert_eq!(entities.len(), 2, "pelvis and knee");
        let pelvis = &entities[0];
        assert_eq!(pelvis["frame_id"], "pelvis");
        assert_eq!(pelvis["frame_locked"], true);
        assert_eq!(pelvis["timestamp"]["sec"], 1);
        assert_eq!(pelvis["models"].as_array().unwrap().len(), 2);
        let data = pelvis["models"][0]["data"].as_str().unwrap();
        let b64 = base64::engine::general_purpose::STANDARD;
        assert_eq!(b64.decode(data).unwrap(), binary_stl(2));
        assert_eq!(pelvis["models"][0]["media_type"], "model/stl");
        // A folder with none of the links' files says what it expected.
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        let e = load(&model, &empty).unwrap_err().to_string();
        assert!(e.contains("expected files named <link>.STL"), "{e}");
        let e = load(&model, &dir.join("absent")).unwrap_err().to_string();
        assert!(e.contains("absent"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
