#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| bt_builder::fuzzing::groot2(data));
