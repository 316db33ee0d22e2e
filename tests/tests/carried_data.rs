//! The data the product's commands need is carried in the repository
//! (`data/`): the calibration tables `bk-train calibrate` fits on and the
//! mocap kicks `bk-train prior` and `retarget` read. Where the project's data
//! folder `../shared` is beside the repository (as in CI), the carried copies
//! are byte for byte the files they were taken from.

use std::path::Path;

/// (under `data/`, under `../shared/`)
const CARRIED: [(&str, &str); 13] = [
    (
        "kick-calibration/README.md",
        "data/kick-calibration/README.md",
    ),
    (
        "kick-calibration/sources.md",
        "data/kick-calibration/sources.md",
    ),
    (
        "kick-calibration/impacts.csv",
        "data/kick-calibration/impacts.csv",
    ),
    (
        "kick-calibration/aero.csv",
        "data/kick-calibration/aero.csv",
    ),
    (
        "kick-calibration/g1-paper-responses.csv",
        "data/kick-calibration/g1-paper-responses.csv",
    ),
    ("motions/g1_kick/README.md", "motions/g1_kick/README.md"),
    (
        "motions/g1_kick/LICENSE.ASAP",
        "motions/g1_kick/LICENSE.ASAP",
    ),
    (
        "motions/g1_kick/kick_level1.robot.csv",
        "motions/g1_kick/kick_level1.robot.csv",
    ),
    (
        "motions/g1_kick/kick_level2.robot.csv",
        "motions/g1_kick/kick_level2.robot.csv",
    ),
    (
        "motions/g1_kick/kick_level3.robot.csv",
        "motions/g1_kick/kick_level3.robot.csv",
    ),
    (
        "motions/g1_kick/kick_level1.human.csv",
        "motions/g1_kick/kick_level1.human.csv",
    ),
    (
        "motions/g1_kick/kick_level2.human.csv",
        "motions/g1_kick/kick_level2.human.csv",
    ),
    (
        "motions/g1_kick/kick_level3.human.csv",
        "motions/g1_kick/kick_level3.human.csv",
    ),
];

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

#[test]
fn every_carried_file_is_there_and_nothing_else() {
    let mut listed: Vec<String> = CARRIED.iter().map(|(mine, _)| mine.to_string()).collect();
    listed.push("README.md".into());
    listed.sort();
    let mut found = Vec::new();
    for sub in ["", "kick-calibration", "motions", "motions/g1_kick"] {
        for e in std::fs::read_dir(repo().join("data").join(sub)).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_file() {
                let name = e.file_name().to_string_lossy().into_owned();
                found.push(if sub.is_empty() {
                    name
                } else {
                    format!("{sub}/{name}")
                });
            }
        }
    }
    found.sort();
    assert_eq!(
        found, listed,
        "data/ holds exactly the carried files and its README"
    );
    let readme = std::fs::read_to_string(repo().join("data/README.md")).unwrap();
    for dir in ["kick-calibration/", "motions/g1_kick/"] {
        assert!(readme.contains(dir), "data/README.md names {dir}");
    }
}

#[test]
fn carried_files_are_the_project_datas_byte_for_byte() {
    let Some(shared) = bk_tests::shared_data_dir() else {
        return;
    };
    for (mine, theirs) in CARRIED.iter() {
        let a = std::fs::read(repo().join("data").join(mine)).unwrap();
        let b = std::fs::read(shared.join(theirs))
            .unwrap_or_else(|e| panic!("{}: {e}", shared.join(theirs).display()));
        assert!(
            a == b,
            "data/{mine} differs from {}",
            shared.join(theirs).display()
        );
    }
}
