//! The shipped Foxglove layout (`tools/foxglove/bk-kick.layout.json`): every
//! panel of the layout tree is configured, and every message path and topic it
//! names exists in what `bk-record` writes (topic, field, array index).

use bk_tools::channels::{self, Kind};
use serde_json::Value;

fn layout() -> Value {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("foxglove/bk-kick.layout.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn leaves(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::String(s) => out.push(s.clone()),
        Value::Object(o) => {
            leaves(&o["first"], out);
            leaves(&o["second"], out);
        }
        other => panic!("not a layout node: {other}"),
    }
}

/// The recorder's JSON schema for `topic`, if it writes that topic.
fn schema_of(topic: &str) -> Option<Value> {
    Kind::ALL
        .into_iter()
        .find(|k| k.json_topic() == topic)
        .map(|k| k.json_schema())
}

#[test]
fn every_panel_is_configured_and_every_path_is_recorded() {
    let l = layout();
    let config = l["configById"].as_object().unwrap();
    let mut panels = Vec::new();
    leaves(&l["layout"], &mut panels);
    let mut ids: Vec<&String> = config.keys().collect();
    ids.sort();
    let mut shown: Vec<&String> = panels.iter().collect();
    shown.sort();
    assert_eq!(
        ids, shown,
        "every configured panel shown, every shown panel configured"
    );
    let mut paths = 0;
    for (id, c) in config {
        for p in c["paths"].as_array().into_iter().flatten() {
            let value = p["value"].as_str().unwrap();
            // "/topic.field[index]" or "/topic.field"
            let (topic, rest) = value
                .split_once('.')
                .unwrap_or_else(|| panic!("{id}: {value}"));
            let (field, index) = match rest.split_once('[') {
                Some((f, i)) => (f, Some(i.trim_end_matches(']').parse::<usize>().unwrap())),
                None => (rest, None),
            };
            let schema =
                schema_of(topic).unwrap_or_else(|| panic!("{id}: {topic} is not recorded"));
            let prop = &schema["properties"][field];
            assert!(!prop.is_null(), "{id}: {topic} has no field {field}");
            if let Some(i) = index {
                let n = prop["maxItems"]
                    .as_u64()
                    .unwrap_or_else(|| panic!("{id}: {field} is not an array"));
                assert!((i as u64) < n, "{id}: {field}[{i}] past {n}");
            }
            paths += 1;
        }
    }
    // six right-leg joints, command and measured; mode and fault flags
    assert_eq!(paths, 6 * 2 + 2);
    let three_d = config.iter().find(|(k, _)| k.starts_with("3D!")).unwrap().1;
    for t in three_d["topics"].as_object().unwrap().keys() {
        assert!(
            [
                channels::ROBOT_SCENE_TOPIC,
                channels::BALL_SCENE_TOPIC,
                channels::BASE_POSE_TOPIC,
                bk_tools::meshes::ROBOT_MESHES_TOPIC,
            ]
            .contains(&t.as_str()),
            "{t}"
        );
    }
    // The Log panel shows the recorder's event log.
    let log = config
        .iter()
        .find(|(k, _)| k.starts_with("RosOut!"))
        .unwrap()
        .1;
    assert_eq!(log["topicToRender"], channels::EVENTS_TOPIC);
    let follow = three_d["followTf"].as_str().unwrap();
    let model = bk_trainer::model::Model::builtin_g1();
    assert!(model.bodies.iter().any(|b| b.name == follow), "{follow}");
}
