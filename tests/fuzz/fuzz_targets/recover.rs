//! Coverage-guided fuzzing of bk-tests' fuzz target `recover` (tests/fuzz/README.md).
#![no_main]

#[global_allocator]
static ALLOC: bk_tests::fuzz::CountingAlloc = bk_tests::fuzz::CountingAlloc;

libfuzzer_sys::fuzz_target!(|data: &[u8]| bk_tests::fuzz::fuzz_one("recover", data));
