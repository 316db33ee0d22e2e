//! Hostile input (issue 18): a short run of `bk-fuzz` over every target in
//! the default suite — the seeds of `tests/fuzz/corpus` (the findings of
//! earlier campaigns among them) and some thousands of mutations each: no
//! panic, no input slower than 2 s, no transient allocation over 256 MiB,
//! every rejection naming the file. The long campaigns (10⁶ inputs a target)
//! are `cargo run --profile fuzz -p bk-tests --bin bk-fuzz`.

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
            "urdf" => 2_000,
            "recording" | "motion" => 10_000,
            _ => 20_000,
        };
        let c = fuzz::campaign(&t, &seeds, 20_261_218, 0, n, |_| {});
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

/// The three inputs the first campaign found in the recording reader (each
/// used to allocate gigabytes or panic inside the mcap crate: a string length
/// of 2.2 GB in a record, one in a chunk header, an uncompressed chunk whose
/// record overruns it) read without a panic, allocating little, damage named.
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
    assert_eq!(seen, 3);
}
