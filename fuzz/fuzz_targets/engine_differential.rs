#![no_main]
//! Target body: `polesynth::fuzzing::engine_differential` (shared with the stable harness).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| polesynth::fuzzing::engine_differential(data));
