//! Streaming throughput of `MatrixWriter` + `MatrixReader` (not a test: timings are data).
//!
//! ```text
//! cargo run --profile ci -p relume-formats --example npy_throughput -- [DIR] [MB]
//! ```
//!
//! Writes a rows × 1024 float32 matrix of about MB megabytes (default 200) into DIR (default
//! the system temp directory) in chunks of 256 rows, then reads it back in chunks of 256
//! rows, and prints MB/s for each direction. The write includes the commit's fsync; the read
//! comes mostly from the page cache, i.e. it measures parsing and conversion, not the disk.

use formats::npy::{MatrixReader, MatrixWriter};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.first().map(std::path::PathBuf::from).unwrap_or_else(std::env::temp_dir);
    let megabytes: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(200);
    let cols = 1024;
    let rows = megabytes * 1_000_000 / (cols * 4);
    let chunk_rows = 256;
    let path = dir.join(format!("npy_throughput.{}.npy", std::process::id()));
    let bytes = (rows * cols * 4) as f64;

    let chunk: Vec<f32> = (0..chunk_rows * cols).map(|i| i as f32 * 0.5).collect();
    let start = Instant::now();
    let mut w = MatrixWriter::create(&path, rows, cols)?;
    let mut written = 0;
    while written < rows {
        let n = chunk_rows.min(rows - written);
        w.write_rows(&chunk[..n * cols])?;
        written += n;
    }
    w.finish()?;
    let write_s = start.elapsed().as_secs_f64();

    let start = Instant::now();
    let mut r = MatrixReader::open(&path)?;
    let mut buf = vec![0.0f32; chunk_rows * cols];
    let mut checksum = 0.0f64;
    loop {
        let n = r.read_rows(&mut buf)?;
        if n == 0 {
            break;
        }
        checksum += buf[(n - 1) * cols] as f64;
    }
    let read_s = start.elapsed().as_secs_f64();
    std::fs::remove_file(&path)?;

    println!("matrix {rows} x {cols} float32 = {:.1} MB, chunks of {chunk_rows} rows", bytes / 1e6);
    println!("MatrixWriter (incl. fsync): {write_s:.3} s = {:.0} MB/s", bytes / 1e6 / write_s);
    println!("MatrixReader:               {read_s:.3} s = {:.0} MB/s", bytes / 1e6 / read_s);
    println!("(checksum {checksum})");
    Ok(())
}
