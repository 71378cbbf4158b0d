#![no_main]
//! Target body: `polesynth::fuzzing::spec_loader` (shared with the stable harness).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| polesynth::fuzzing::spec_loader(data));
