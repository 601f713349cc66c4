//! Arbitrary bytes as a TOML scenario: parse, round trip, convert, and (if short) run.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sins_fuzz::scenario_toml(data));
