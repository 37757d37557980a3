#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| actaim_fuzz_targets::encoder(data));
