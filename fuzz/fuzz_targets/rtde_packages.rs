//! An RTDE byte stream (msp-rtde): framing and decoding in both directions and both protocol
//! versions never panic, and every package a decoder accepts encodes back to a package that
//! decodes to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use msp_rtde::package::split;
use msp_rtde::{Package, decode_from_client, decode_from_controller};

fuzz_target!(|data: &[u8]| {
    for version in [1u16, 2] {
        let mut rest = data;
        while let Ok(Some(f)) = split(rest) {
            for from_controller in [true, false] {
                let decode = |code: u8, payload: &[u8]| {
                    if from_controller {
                        decode_from_controller(code, payload, version)
                    } else {
                        decode_from_client(code, payload, version)
                    }
                };
                if let Ok(p) = decode(f.code, f.payload) {
                    again(&p, version, decode);
                }
            }
            rest = f.rest;
        }
    }
});

/// A decoded package, encoded and decoded again, is itself (a NaN frequency aside, which
/// the encoder refuses).
fn again(p: &Package, version: u16, decode: impl Fn(u8, &[u8]) -> msp_rtde::Result<Package>) {
    let mut bytes = Vec::new();
    if p.encode(version, &mut bytes).is_err() {
        return;
    }
    let f = split(&bytes).expect("a header it wrote").expect("a whole package");
    let back = decode(f.code, f.payload).expect("a package it wrote decodes");
    assert_eq!(&back, p);
}
