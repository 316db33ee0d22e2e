//! The recorded channels: one per iceoryx2 service, each written twice — as
//! JSON with a JSON Schema (`/bk/<service>`, what Foxglove shows) and as the
//! message's raw bytes (`/bk/<service>/raw`, what a replay reads bit-exactly) —
//! plus the 3-D views Foxglove draws (`/viz/...`).

use bk_firmware_config::ServiceNames;
use bk_shared::ipc::{
    BallState, JointCommand, LowState, Message, OperatorCommand, RuntimeStatus, SimTruth,
    TickRecord,
};
use serde_json::{Value, json};

/// Message encoding of the raw channels: the message's `repr(C)` bytes
/// (little-endian), layout named by the schema name (the type name).
pub const RAW_ENCODING: &str = "x-bk-pod";

/// The message types that travel over the services.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// [`LowState`].
    LowState,
    /// [`BallState`].
    BallState,
    /// [`JointCommand`].
    JointCommand,
    /// [`RuntimeStatus`].
    RuntimeStatus,
    /// [`OperatorCommand`].
    Operator,
    /// [`TickRecord`].
    TickRecord,
    /// [`SimTruth`].
    SimTruth,
}

impl Kind {
    /// Every kind.
    pub const ALL: [Kind; 7] = [
        Kind::LowState,
        Kind::BallState,
        Kind::JointCommand,
        Kind::RuntimeStatus,
        Kind::Operator,
        Kind::TickRecord,
        Kind::SimTruth,
    ];

    /// The type name (schema name of the raw channel).
    pub fn type_name(self) -> &'static str {
        match self {
            Kind::LowState => LowState::TYPE_NAME,
            Kind::BallState => BallState::TYPE_NAME,
            Kind::JointCommand => JointCommand::TYPE_NAME,
            Kind::RuntimeStatus => RuntimeStatus::TYPE_NAME,
            Kind::Operator => OperatorCommand::TYPE_NAME,
            Kind::TickRecord => TickRecord::TYPE_NAME,
            Kind::SimTruth => SimTruth::TYPE_NAME,
        }
    }

    /// From a type name.
    pub fn from_type_name(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.type_name() == name)
    }

    /// The short topic name (`/bk/<short>`).
    pub fn short(self) -> &'static str {
        match self {
            Kind::LowState => "low_state",
            Kind::BallState => "ball_state",
            Kind::JointCommand => "joint_command",
            Kind::RuntimeStatus => "status",
            Kind::Operator => "operator",
            Kind::TickRecord => "tick_record",
            Kind::SimTruth => "sim_truth",
        }
    }

    /// The service this kind travels on.
    pub fn service(self, s: &ServiceNames) -> &str {
        match self {
            Kind::LowState => &s.low_state,
            Kind::BallState => &s.ball_state,
            Kind::JointCommand => &s.joint_command,
            Kind::RuntimeStatus => &s.status,
            Kind::Operator => &s.operator,
            Kind::TickRecord => &s.tick_record,
            Kind::SimTruth => &s.sim_truth,
        }
    }

    /// The JSON channel's topic.
    pub fn json_topic(self) -> String {
        format!("/bk/{}", self.short())
    }

    /// The raw channel's topic.
    pub fn raw_topic(self) -> String {
        format!("/bk/{}/raw", self.short())
    }

    /// Size of one message, bytes.
    pub fn size(self) -> usize {
        match self {
            Kind::LowState => size_of::<LowState>(),
            Kind::BallState => size_of::<BallState>(),
            Kind::JointCommand => size_of::<JointCommand>(),
            Kind::RuntimeStatus => size_of::<RuntimeStatus>(),
            Kind::Operator => size_of::<OperatorCommand>(),
            Kind::TickRecord => size_of::<TickRecord>(),
            Kind::SimTruth => size_of::<SimTruth>(),
        }
    }

    /// A JSON value of a default message (for the schema).
    fn sample(self) -> Value {
        let v = match self {
            Kind::LowState => serde_json::to_value(LowState::new()),
            Kind::BallState => serde_json::to_value(BallState::new()),
            Kind::JointCommand => serde_json::to_value(JointCommand::new()),
            Kind::RuntimeStatus => serde_json::to_value(RuntimeStatus::new()),
            Kind::Operator => {
                serde_json::to_value(OperatorCommand::new(bk_shared::ipc::OperatorAction::None))
            }
            Kind::TickRecord => serde_json::to_value(TickRecord::new()),
            Kind::SimTruth => serde_json::to_value(SimTruth::new()),
        };
        v.expect("the messages serialise")
    }

    /// The JSON Schema of the JSON channel.
    pub fn json_schema(self) -> Value {
        let mut s = schema_of(&self.sample());
        s["title"] = json!(self.type_name());
        s
    }

    /// The message's JSON (non-finite floats become `null`).
    pub fn to_json(self, raw: &[u8]) -> Result<Vec<u8>, bk_shared::ipc::DecodeError> {
        fn enc<T: Message + serde::Serialize>(
            raw: &[u8],
        ) -> Result<Vec<u8>, bk_shared::ipc::DecodeError> {
            let m = T::from_bytes(raw)?;
            Ok(serde_json::to_vec(&m).expect("the messages serialise"))
        }
        match self {
            Kind::LowState => enc::<LowState>(raw),
            Kind::BallState => enc::<BallState>(raw),
            Kind::JointCommand => enc::<JointCommand>(raw),
            Kind::RuntimeStatus => enc::<RuntimeStatus>(raw),
            Kind::Operator => enc::<OperatorCommand>(raw),
            Kind::TickRecord => enc::<TickRecord>(raw),
            Kind::SimTruth => enc::<SimTruth>(raw),
        }
    }
}

/// A JSON Schema describing values shaped like `v`: integers stay integers,
/// floats may be `null` (how JSON writes NaN and infinities).
pub fn schema_of(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let props: serde_json::Map<String, Value> =
                m.iter().map(|(k, v)| (k.clone(), schema_of(v))).collect();
            let keys: Vec<&String> = m.keys().collect();
            json!({"type": "object", "properties": props, "required": keys})
        }
        Value::Array(a) => {
            let items = a.first().map_or(json!({}), schema_of);
            json!({"type": "array", "items": items, "minItems": a.len(), "maxItems": a.len()})
        }
        Value::Number(n) if n.is_f64() => json!({"type": ["number", "null"]}),
        Value::Number(_) => json!({"type": "integer"}),
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Null => json!({"type": ["number", "null"]}),
    }
}

/// The 3-D topics: the pelvis pose (`foxglove.PoseInFrame`) and the ball as a
/// sphere with its recent path (`foxglove.SceneUpdate`), both in frame `world`.
pub const BASE_POSE_TOPIC: &str = "/viz/base_pose";
/// See [`BASE_POSE_TOPIC`].
pub const BALL_SCENE_TOPIC: &str = "/viz/ball";

/// Every link of the G1 as a `foxglove.FrameTransforms` each tick: `world` →
/// `pelvis` from the base pose, then each link from its parent by the forward
/// kinematics of the measured joint angles (the frame names are the URDF's
/// link names, so a URDF layer in Foxglove's 3D panel attaches its meshes to
/// them).
pub const FRAMES_TOPIC: &str = "/tf";

/// `foxglove.FrameTransforms`.
pub fn frame_transforms_schema() -> Value {
    json!({"title": "foxglove.FrameTransforms", "type": "object", "properties": {
        "transforms": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": time_schema(), "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"}, "translation": vec3_schema(),
            "rotation": {"type": "object", "properties": {
                "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}
        }}}
    }})
}

/// The robot's frame tree at `ns` as `foxglove.FrameTransforms` JSON: the
/// pelvis at `base_position` / `base_quat` (w, x, y, z) in `world`, and every
/// other body of `model` relative to its parent for the joint angles `q`
/// (joint-table order).
pub fn frame_transforms_json(
    model: &bk_trainer::model::Model,
    base_position: [f32; 3],
    base_quat: [f32; 4],
    q: &[f32; bk_shared::joints::NUM_JOINTS],
    ns: u64,
) -> Vec<u8> {
    let base =
        bk_trainer::model::isometry_wxyz(base_position.map(f64::from), base_quat.map(f64::from));
    let table = q.map(f64::from);
    let q_model = model
        .q_from_table(&table)
        .unwrap_or_else(|| vec![0.0; model.dof()]);
    let poses = model.body_poses(&base, &q_model);
    let transforms: Vec<Value> = model
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let (parent, rel) = match b.parent {
                Some(p) => (model.bodies[p].name.as_str(), poses[p].inverse() * poses[i]),
                None => ("world", poses[i]),
            };
            let t = rel.translation.vector;
            let r = rel.rotation;
            json!({
                "timestamp": stamp(ns), "parent_frame_id": parent, "child_frame_id": b.name,
                "translation": {"x": t.x, "y": t.y, "z": t.z},
                "rotation": {"x": r.i, "y": r.j, "z": r.k, "w": r.w}
            })
        })
        .collect();
    serde_json::to_vec(&json!({ "transforms": transforms })).expect("serialises")
}

/// The robot drawn from primitives in its own link frames (`foxglove.SceneUpdate`,
/// frame-locked: they move with `/tf`): a line from each link's origin to each
/// child joint and a dot at each joint. Foxglove's URDF layer needs the URDF
/// and its meshes at a URL or a local path, which a recording does not carry;
/// this needs nothing but the file.
pub const ROBOT_SCENE_TOPIC: &str = "/viz/robot";

/// The robot's link primitives at `ns` (see [`ROBOT_SCENE_TOPIC`]).
pub fn robot_scene_json(model: &bk_trainer::model::Model, ns: u64) -> Vec<u8> {
    let identity = json!({"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}});
    let entities: Vec<Value> = model
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let mut points = Vec::new();
            for c in model.bodies.iter().filter(|c| c.parent == Some(i)) {
                if let Some(j) = &c.joint {
                    let t = j.origin.translation.vector;
                    points.push(json!({"x": 0, "y": 0, "z": 0}));
                    points.push(json!({"x": t.x, "y": t.y, "z": t.z}));
                }
            }
            scene_entity(ns, &b.name, &format!("link/{}", b.name), true, json!({
                "spheres": [{"pose": identity, "size": {"x": 0.05, "y": 0.05, "z": 0.05},
                             "color": {"r": 0.2, "g": 0.45, "b": 0.85, "a": 1.0}}],
                // type 2: LINE_LIST (pairs of points)
                "lines": [{"type": 2, "pose": identity, "thickness": 0.035, "scale_invariant": false,
                           "points": points, "color": {"r": 0.55, "g": 0.6, "b": 0.68, "a": 1.0},
                           "colors": [], "indices": []}]
            }))
        })
        .collect();
    serde_json::to_vec(&json!({"deletions": [], "entities": entities})).expect("serialises")
}

/// The runtime's mode changes and faults in words, as `foxglove.Log` (one
/// message when the mode, the fault flags or what damped it change), for
/// Foxglove's Log panel.
pub const EVENTS_TOPIC: &str = "/bk/events";

/// `foxglove.Log`.
pub fn log_schema() -> Value {
    json!({"title": "foxglove.Log", "type": "object", "properties": {
        "timestamp": time_schema(), "level": {"type": "integer", "minimum": 0, "maximum": 5},
        "message": {"type": "string"}, "name": {"type": "string"},
        "file": {"type": "string"}, "line": {"type": "integer", "minimum": 0}},
        "required": ["timestamp", "level", "message", "name", "file", "line"]})
}

/// What [`status_event_json`] compares: a new event when it changes.
pub fn status_event_key(s: &RuntimeStatus) -> (u32, u32, u32, u32) {
    (s.mode, s.fault_flags, s.trip_fault, s.trip_subject)
}

/// A status as a `foxglove.Log` message: the mode, the faults by name and,
/// once a fault damped the runtime, what tripped it (joint or sensor, value,
/// limit). Level ERROR when a fault damped, WARNING for a fault that did not
/// (an overrun), INFO otherwise.
pub fn status_event_json(s: &RuntimeStatus) -> Vec<u8> {
    use bk_shared::ipc::fault::Words;
    let mode = bk_shared::ipc::ModeName(s.mode);
    let trip = s.trip();
    let mut message = format!(
        "{mode} at tick {}; faults {}",
        s.sequence,
        Words::names(s.fault_flags)
    );
    if trip.is_some() {
        message += &format!("; damped by {trip}");
    }
    let level = match (trip.is_some(), s.fault_flags != 0) {
        (true, _) => 4,
        (false, true) => 3,
        (false, false) => 2,
    };
    serde_json::to_vec(&json!({
        "timestamp": stamp(s.timestamp_ns), "level": level, "message": message,
        "name": "bk-runtime", "file": "", "line": 0
    }))
    .expect("serialises")
}

fn time_schema() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}})
}

fn vec3_schema() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

fn pose_schema() -> Value {
    json!({"type": "object", "properties": {
        "position": vec3_schema(),
        "orientation": {"type": "object", "properties": {
            "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}
    }})
}

/// `foxglove.PoseInFrame` (the subset written).
pub fn pose_in_frame_schema() -> Value {
    json!({"title": "foxglove.PoseInFrame", "type": "object", "properties": {
        "timestamp": time_schema(), "frame_id": {"type": "string"}, "pose": pose_schema()}})
}

/// `foxglove.SceneUpdate` (the subset written: spheres, line strips and
/// embedded models).
pub fn scene_update_schema() -> Value {
    let color = json!({"type": "object", "properties": {
        "r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}});
    json!({"title": "foxglove.SceneUpdate", "type": "object", "properties": {
        "deletions": {"type": "array", "items": {"type": "object"}},
        "entities": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": time_schema(), "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": time_schema(), "frame_locked": {"type": "boolean"},
            "spheres": {"type": "array", "items": {"type": "object", "properties": {
                "pose": pose_schema(), "size": vec3_schema(), "color": color.clone()}}},
            "lines": {"type": "array", "items": {"type": "object", "properties": {
                "type": {"type": "integer"}, "pose": pose_schema(), "thickness": {"type": "number"},
                "scale_invariant": {"type": "boolean"},
                "points": {"type": "array", "items": vec3_schema()}, "color": color.clone()}}},
            "metadata": {"type": "array", "items": {"type": "object", "properties": {
                "key": {"type": "string"}, "value": {"type": "string"}}}},
            "models": {"type": "array", "items": {"type": "object", "properties": {
                "pose": pose_schema(), "scale": vec3_schema(), "color": color,
                "override_color": {"type": "boolean"}, "url": {"type": "string"},
                "media_type": {"type": "string"},
                "data": {"type": "string", "contentEncoding": "base64"}}}}
        }}}
    }})
}

/// A `foxglove.SceneEntity` stamped `ns` that never expires, with every field
/// Foxglove's schema requires: the primitive arrays and `metadata` of `parts`
/// (an object such as `{"spheres": [...]}`), the others empty.
pub fn scene_entity(ns: u64, frame_id: &str, id: &str, frame_locked: bool, parts: Value) -> Value {
    let mut e = json!({
        "timestamp": stamp(ns), "frame_id": frame_id, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame_locked, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    });
    if let Value::Object(parts) = parts {
        for (k, v) in parts {
            e[k] = v;
        }
    }
    e
}

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// The height the base is drawn at when only the robot's own sensors are
/// recorded (no ground truth): the G1's pelvis standing in its default pose
/// (ASAP's MJCF starts it at 0.793 m). The IMU gives the orientation.
pub const IMU_BASE_HEIGHT_M: f32 = 0.793;

/// A pelvis pose (`[w, x, y, z]` quaternion) as `foxglove.PoseInFrame` JSON in `world`.
pub fn base_pose_json(ns: u64, position: [f32; 3], quat: [f32; 4]) -> Vec<u8> {
    let [w, x, y, z] = quat;
    let [px, py, pz] = position;
    serde_json::to_vec(&json!({
        "timestamp": stamp(ns), "frame_id": "world",
        "pose": {"position": {"x": px, "y": py, "z": pz}, "orientation": {"x": x, "y": y, "z": z, "w": w}}
    }))
    .expect("serialises")
}

/// A ball the robot's estimator sees ([`bk_shared::ipc::BallState`]: its
/// centre in the pelvis frame) as a `foxglove.SceneUpdate` sphere in frame
/// `pelvis`: on the robot, where no ground truth draws it.
pub fn estimated_ball_scene_json(b: &bk_shared::ipc::BallState, radius: f32) -> Vec<u8> {
    serde_json::to_vec(&json!({
        "deletions": [],
        "entities": [scene_entity(b.timestamp_ns, "pelvis", "ball", false, json!({
            "spheres": [ball_sphere(b.position, radius)]
        }))]
    }))
    .expect("serialises")
}

/// The ball as a `foxglove.SpherePrimitive` centred at `position` in its frame.
fn ball_sphere([x, y, z]: [f32; 3], radius: f32) -> Value {
    let d = 2.0 * radius;
    json!({
        "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
        "size": {"x": d, "y": d, "z": d}, "color": {"r": 1.0, "g": 0.85, "b": 0.1, "a": 1.0}
    })
}

/// The ball of a [`SimTruth`] and its path so far as `foxglove.SceneUpdate` JSON.
pub fn ball_scene_json(t: &SimTruth, radius: f32, path: &[[f32; 3]]) -> Vec<u8> {
    let identity = json!({"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}});
    let points: Vec<Value> = path
        .iter()
        .map(|p| json!({"x": p[0], "y": p[1], "z": p[2]}))
        .collect();
    serde_json::to_vec(&json!({
        "deletions": [],
        "entities": [scene_entity(t.timestamp_ns, "world", "ball", false, json!({
            "spheres": [ball_sphere(t.ball_position, radius)],
            "lines": [{
                "type": 0, "pose": identity, "thickness": 0.01, "scale_invariant": false,
                "points": points, "color": {"r": 1.0, "g": 0.5, "b": 0.0, "a": 0.8},
                "colors": [], "indices": []
            }]
        }))]
    }))
    .expect("serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_tree_is_complete_and_composes_to_the_forward_kinematics() {
        use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
        let model = bk_trainer::model::Model::builtin_g1();
        let mut q = bk_shared::joints::DEFAULT_POSE;
        q[3] = 0.9; // left knee bent
        q[16] = 1.1; // left shoulder roll out
        let (pos, quat) = ([0.1f32, -0.2, 0.78], [0.995f32, 0.0, 0.0998, 0.0]);
        let v: Value =
            serde_json::from_slice(&frame_transforms_json(&model, pos, quat, &q, 5_000_000))
                .unwrap();
        let tf = v["transforms"].as_array().unwrap();
        assert_eq!(tf.len(), model.bodies.len());
        let mut parent = std::collections::HashMap::new();
        let mut rel = std::collections::HashMap::new();
        for t in tf {
            let child = t["child_frame_id"].as_str().unwrap().to_string();
            let f = |o: &Value, k: &str| o[k].as_f64().unwrap();
            let (tr, r) = (&t["translation"], &t["rotation"]);
            let iso = Isometry3::from_parts(
                Translation3::new(f(tr, "x"), f(tr, "y"), f(tr, "z")),
                UnitQuaternion::from_quaternion(Quaternion::new(
                    f(r, "w"),
                    f(r, "x"),
                    f(r, "y"),
                    f(r, "z"),
                )),
            );
            assert_eq!(t["timestamp"]["nsec"], 5_000_000);
            assert!(
                parent
                    .insert(
                        child.clone(),
                        t["parent_frame_id"].as_str().unwrap().to_string()
                    )
                    .is_none(),
                "{child} twice"
            );
            rel.insert(child, iso);
        }
        // every link reaches `world` through its parents, and the composed
        // transforms are the model's forward kinematics
        let base = bk_trainer::model::isometry_wxyz(pos.map(f64::from), quat.map(f64::from));
        let fk = model.body_poses(&base, &model.q_from_table(&q.map(f64::from)).unwrap());
        for (i, b) in model.bodies.iter().enumerate() {
            let (mut frame, mut pose, mut hops) = (b.name.clone(), Isometry3::identity(), 0);
            while frame != "world" {
                pose = rel[&frame] * pose;
                frame = parent[&frame].clone();
                hops += 1;
                assert!(hops <= model.bodies.len(), "{} loops", b.name);
            }
            let d = (pose.translation.vector - fk[i].translation.vector).norm();
            assert!(d < 1e-5, "{}: {d} m from the forward kinematics", b.name);
            assert!(pose.rotation.angle_to(&fk[i].rotation) < 1e-5, "{}", b.name);
        }
        assert_eq!(parent["pelvis"], "world");
        let foot = &fk[model
            .bodies
            .iter()
            .position(|b| b.name == "left_ankle_roll_link")
            .unwrap()];
        assert!(
            foot.translation.vector.z < 0.3
                && (foot.translation.vector - Vector3::new(0.1, -0.2, 0.78)).norm() > 0.4
        );
        let schema = frame_transforms_schema();
        assert_eq!(schema["title"], "foxglove.FrameTransforms");
        // the primitives: one frame-locked entity per link, in that link's frame,
        // a line to every child joint (bodies − 1 in all)
        let v: Value = serde_json::from_slice(&robot_scene_json(&model, 7)).unwrap();
        let e = v["entities"].as_array().unwrap();
        assert_eq!(e.len(), model.bodies.len());
        let segments: usize = e
            .iter()
            .map(|x| x["lines"][0]["points"].as_array().unwrap().len() / 2)
            .sum();
        assert_eq!(segments, model.bodies.len() - 1);
        assert!(
            e.iter().all(|x| x["frame_locked"] == true
                && parent.contains_key(x["frame_id"].as_str().unwrap()))
        );
    }

    #[test]
    fn schemas_describe_the_json_of_every_message() {
        for k in Kind::ALL {
            let s = k.json_schema();
            assert_eq!(s["title"], k.type_name());
            assert_eq!(s["type"], "object");
            assert_eq!(s["properties"]["version"]["type"], "integer", "{k:?}");
            assert_eq!(Kind::from_type_name(k.type_name()), Some(k));
        }
        let low = Kind::LowState.json_schema();
        assert_eq!(low["properties"]["joint_pos"]["maxItems"], 23);
        assert_eq!(
            low["properties"]["joint_pos"]["items"]["type"],
            json!(["number", "null"])
        );
        let rec = Kind::TickRecord.json_schema();
        assert_eq!(
            rec["properties"]["low_state"]["properties"]["sequence"]["type"],
            "integer"
        );
    }

    #[test]
    fn json_of_a_message_keeps_its_values() {
        let mut c = JointCommand::new();
        c.sequence = 77;
        c.tau_ff[2] = 1.5;
        c.q[0] = f32::NAN;
        let j: Value =
            serde_json::from_slice(&Kind::JointCommand.to_json(c.as_bytes()).unwrap()).unwrap();
        assert_eq!(j["sequence"], 77);
        assert_eq!(j["tau_ff"][2], 1.5);
        assert!(j["q"][0].is_null());
        assert!(Kind::JointCommand.to_json(&c.as_bytes()[..10]).is_err());
    }
}
