#![no_main]
//! Target body: `polesynth::fuzzing::expr_parser` (shared with the stable harness).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| polesynth::fuzzing::expr_parser(data));
