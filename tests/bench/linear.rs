//! `cargo bench --bench linear`: every reader's time on a generated 1 MB input against a 100 KB one of the
//! same shape, measured in the same run (a ratio near 10 is linear, a quadratic reader gives about 100).
//! Exits 1 when a ratio is over 40.

#[path = "../support/big_inputs.rs"]
mod big_inputs;

fn main() {
    let (lines, slow) = big_inputs::measure(&big_inputs::all_shapes());
    println!(
        "bt-builder linear-time benchmark: 100 KB vs 1 MB per input shape (fastest of a few runs)"
    );
    for l in &lines {
        println!("{l}");
    }
    if slow.is_empty() {
        println!("PASS every reader grows about linearly (1 MB within 40x of 100 KB)");
    } else {
        println!("FAIL not linear: {slow:?}");
        std::process::exit(1);
    }
}
