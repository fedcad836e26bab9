//! Deterministic data parallelism over fixed-size chunks of rows.
//!
//! Chunk boundaries never depend on the number of threads and partial results are combined in
//! chunk order, so a fit gives the same bits on a 2-core laptop and a 64-core server.

use std::ops::Range;

/// Rows per chunk: large enough to amortise a thread hand-off, small enough to balance 2 cores.
pub const CHUNK_ROWS: usize = 2048;

fn threads(chunks: usize) -> usize {
    let available = std::thread::available_parallelism().map_or(1, |n| n.get());
    available.min(chunks).max(1)
}

/// Calls `f` on each chunk of `0..n` (in parallel) and returns the results in chunk order.
pub fn map_chunks<T: Send>(n: usize, f: impl Fn(Range<usize>) -> T + Sync) -> Vec<T> {
    let chunks = n.div_ceil(CHUNK_ROWS);
    let workers = threads(chunks);
    let range = |c: usize| c * CHUNK_ROWS..((c + 1) * CHUNK_ROWS).min(n);
    if workers <= 1 {
        return (0..chunks).map(|c| f(range(c))).collect();
    }
    let mut out: Vec<(usize, T)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let f = &f;
                s.spawn(move || {
                    (w..chunks)
                        .step_by(workers)
                        .map(|c| (c, f(range(c))))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker thread panicked"))
            .collect()
    });
    out.sort_by_key(|(c, _)| *c);
    out.into_iter().map(|(_, t)| t).collect()
}

/// Like [`map_chunks`], also handing each chunk its rows of `buf` (`width` values per row) to fill.
pub fn map_chunks_mut<T: Send>(
    n: usize,
    width: usize,
    buf: &mut [f64],
    f: impl Fn(Range<usize>, &mut [f64]) -> T + Sync,
) -> Vec<T> {
    assert_eq!(buf.len(), n * width);
    let chunks = n.div_ceil(CHUNK_ROWS);
    let workers = threads(chunks);
    let mut per_worker: Vec<Vec<(usize, &mut [f64])>> = (0..workers).map(|_| Vec::new()).collect();
    for (c, slice) in buf.chunks_mut(CHUNK_ROWS * width.max(1)).enumerate() {
        per_worker[c % workers].push((c, slice));
    }
    let range = |c: usize| c * CHUNK_ROWS..((c + 1) * CHUNK_ROWS).min(n);
    let mut out: Vec<(usize, T)> = if workers <= 1 {
        per_worker
            .pop()
            .unwrap_or_default()
            .into_iter()
            .map(|(c, s)| (c, f(range(c), s)))
            .collect()
    } else {
        std::thread::scope(|s| {
            let handles: Vec<_> = per_worker
                .into_iter()
                .map(|jobs| {
                    let f = &f;
                    s.spawn(move || {
                        jobs.into_iter()
                            .map(|(c, s)| (c, f(range(c), s)))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("worker thread panicked"))
                .collect()
        })
    };
    out.sort_by_key(|(c, _)| *c);
    out.into_iter().map(|(_, t)| t).collect()
}
