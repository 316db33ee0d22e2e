//! Hostile input (issue 18): a short run of `bk-fuzz` over every target in
//! the default suite — the seeds of `tests/fuzz/corpus` (the findings of
//! earlier campaigns among them) and some thousands of mutations each: no
//! panic, no transient allocation over 256 MiB,
//! every rejection naming the file. The long campaigns (10⁶ inputs a target)
//! are `cargo run --profile fuzz -p bk-tests --bin bk-fuzz`; coverage-guided
//! fuzzing of the same targets is `tests/fuzz/` (nightly, libFuzzer), whose
//! corpora the seeds here include.

use bk_tests::fuzz::{self, CountingAlloc};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// One test at a time: the allocation counters are the process's.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn every_reader_survives_hostile_input() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for t in fuzz::targets() {
        let seeds: Vec<Vec<u8>> = fuzz::corpus(t.name).into_iter().map(|(_, b)| b).collect();
        if seeds.is_empty() {
            assert_eq!(t.name, "urdf", "only the URDFs come from elsewhere");
            println!("SKIPPED: urdf (the project data folder's URDFs are its seeds)");
            continue;
        }
        // The seeds themselves (findings kept as regressions), then mutations.
        for (i, s) in seeds.iter().enumerate() {
            let r = std::panic::catch_unwind(|| (t.run)(s, std::path::Path::new(t.path)));
            assert!(r.is_ok(), "{}: seed {i} panicked", t.name);
        }
        let n = match t.name {
            "urdf" | "recover" => 2_000,
            "recording" | "motion" => 10_000,
            _ => 20_000,
        };
        // Time is not judged here (the machine's speed must not decide a
        // test); `bk-fuzz` and libFuzzer judge it.
        let c = fuzz::campaign(&t, &seeds, 20_261_218, 0, n, None, |_| {});
        println!(
            "{}: {} executions, {} accepted, {} rejected, slowest {:?}, largest transient allocation {} KiB",
            t.name,
            c.executions,
            c.accepted,
            c.rejected,
            c.slowest,
            c.peak_bytes >> 10
        );
        assert!(c.rejected > 0 && c.accepted + c.rejected == n, "{}", t.name);
        assert!(
            c.findings.is_empty(),
            "{}",
            c.findings
                .iter()
                .map(|f| f.to_string())
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
}

/// The inputs the campaigns found in the recording reader read without a
/// panic, allocating little, damage named. Each used to allocate gigabytes or
/// panic inside the mcap crate: a string length of 2.2 GB in a record, one in
/// a chunk header, an uncompressed chunk whose record overruns it (the first
/// stable campaign), an attachment that ends before its CRC, and a chunk
/// index whose offset map is no whole number of entries, which shifted the
/// crate onto a 3.7 GB string length (libFuzzer).
#[test]
fn the_recording_findings_are_clear_errors() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/recording");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if !p
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("finding-")
        {
            continue;
        }
        let bytes = std::fs::read(&p).unwrap();
        let base = CountingAlloc::reset_peak();
        let r = bk_tools::log::read_from_bytes(&p, &bytes);
        let (peak, _) = CountingAlloc::peak();
        assert!(
            peak.saturating_sub(base) < 64 << 20,
            "{}: {} bytes",
            p.display(),
            peak - base
        );
        match r {
            // (damage in the summary section, which the reader does not need, reads whole)
            Ok(rec) => {
                if let Some(cut) = rec.cut {
                    assert!(cut.to_string().contains("finding-"), "{cut}");
                }
            }
            Err(e) => assert!(e.to_string().contains("finding-"), "{e}"),
        }
        seen += 1;
    }
    assert_eq!(seen, 5);
}

/// `lowstate-crc`'s fixup: a mutated frame's CRC (its last field, in the
/// frame's byte order) is made to match, so the bridge's checks behind the CRC
/// see it; without the fixup the bridge drops it as a CRC failure.
#[test]
fn the_lowstate_crc_fixup_gets_a_mutant_past_the_crc() {
    let targets = fuzz::targets();
    let fixed = targets.iter().find(|t| t.name == "lowstate-crc").unwrap();
    let plain = targets.iter().find(|t| t.name == "lowstate").unwrap();
    let seed = fuzz::corpus("lowstate")
        .into_iter()
        .find(|(p, _)| p.ends_with("standing.cdr"))
        .unwrap()
        .1;
    let frame = bk_shared::unitree::LowState::from_cdr(&seed).unwrap();
    assert!(frame.crc_ok());
    assert_eq!(seed[seed.len() - 4..], frame.crc.to_le_bytes());
    // One byte of the frame changed: a CRC failure.
    let mut b = seed.clone();
    b[12] ^= 0x5a;
    let e = (plain.run)(&b, std::path::Path::new("")).unwrap_err();
    assert_eq!(e, "Crc");
    (fixed.fixup)(&mut b);
    assert_ne!(b, seed);
    assert!(bk_shared::unitree::LowState::from_cdr(&b).unwrap().crc_ok());
    assert_eq!((fixed.run)(&b, std::path::Path::new("")), Ok(()));
    // Big endian too.
    let mut be = seed.clone();
    be[1] = 0;
    (fixed.fixup)(&mut be);
    assert!(
        bk_shared::unitree::LowState::from_cdr(&be)
            .unwrap()
            .crc_ok()
    );
    // A frame that does not decode is left as it is.
    let mut short = seed[..100].to_vec();
    (fixed.fixup)(&mut short);
    assert_eq!(short, seed[..100]);
}

/// The finding of coverage-guided fuzzing in `bk-record --recover`: a channel
/// whose schema was never written was counted as recovered although the
/// writer refused it. Now it is the cut, the counts are what the output holds,
/// and recovering the output again changes nothing (the target's oracle).
#[test]
fn a_recovered_channel_is_counted_only_once_written() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/recover");
    let input = dir.join("finding-unknown-schema.mcap");
    let out = std::env::temp_dir().join(format!("bk-recover-finding-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let r = bk_tools::log::recover(&input, &out.join("a.mcap")).unwrap();
    let cut = r.cut.as_ref().expect("the damage is named");
    assert!(cut.reason.contains("unknown schema 116"), "{}", cut.reason);
    let again = bk_tools::log::recover(&out.join("a.mcap"), &out.join("b.mcap")).unwrap();
    assert!(again.cut.is_none());
    assert_eq!(
        (again.schemas, again.channels, again.messages),
        (r.schemas, r.channels, r.messages)
    );
    assert_eq!(r.channels, 11);
    let t = fuzz::targets();
    let recover = t.iter().find(|t| t.name == "recover").unwrap();
    assert_eq!(
        (recover.run)(
            &std::fs::read(&input).unwrap(),
            std::path::Path::new(recover.path)
        ),
        Ok(())
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// The coverage-guided set-up (`tests/fuzz/`) fuzzes bk-tests' own targets:
/// each binary names one target, each is declared, and `run.sh` seeds it from
/// the folder its `Target::seeds` names.
#[test]
fn the_libfuzzer_targets_are_the_stable_ones() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let targets = fuzz::targets();
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let script = std::fs::read_to_string(root.join("seeds.sh")).unwrap();
    let mut seen = 0;
    for e in std::fs::read_dir(root.join("fuzz_targets")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let t = targets
            .iter()
            .find(|t| t.name == name)
            .unwrap_or_else(|| panic!("{}: no bk-tests target {name}", p.display()));
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.contains(&format!("fuzz_one(\"{name}\", data)")),
            "{}",
            p.display()
        );
        assert!(
            manifest.contains(&format!(
                "name = \"{name}\"\npath = \"fuzz_targets/{name}.rs\""
            )),
            "{name} not declared in tests/fuzz/Cargo.toml"
        );
        if t.seeds == t.name {
            assert!(!script.contains(&format!("  {name}) echo")), "{name}");
        } else {
            assert!(
                script.contains(&format!("  {name}) echo {} ;;", t.seeds)),
                "seeds.sh seeds {name} from another folder than {}",
                t.seeds
            );
        }
        seen += 1;
    }
    assert!(seen >= 8, "{seen} libFuzzer targets");
}

/// Time is judged on the input's CPU time, and only where a campaign asks:
/// a paused or preempted fuzzer is no finding (a thread asleep spends no CPU
/// time), an input over the limit is one, and the test suite's campaign (no
/// limit) never judges time.
#[test]
fn slowness_is_cpu_time_and_judged_only_where_asked() {
    let t = &fuzz::targets()[0];
    let accepted = fuzz::Outcome::Accepted;
    let slow = std::time::Duration::from_millis(5);
    let over = std::time::Duration::from_millis(6);
    assert!(fuzz::judge(t, &accepted, over, None, 0, 0).is_empty());
    let found = fuzz::judge(t, &accepted, over, Some(slow), 0, 0);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].contains("CPU time"), "{found:?}");
    assert!(fuzz::judge(t, &accepted, slow, Some(slow), 0, 0).is_empty());
    let before = fuzz::thread_cpu_time();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let asleep = fuzz::thread_cpu_time().saturating_sub(before);
    assert!(asleep < std::time::Duration::from_millis(100), "{asleep:?}");
}
