//! The sparse × sparse relighting product B = T̂·L̂ (Ng, Ramamoorthi, Hanrahan 2003, §5):
//! T̂ the wavelet-compressed transport, L̂ the K kept lighting terms.
//!
//! Walking CSR rows costs O(nnz) per frame whatever K is. Walking only the K kept *columns*
//! costs Σⱼ nnz(T̂·ⱼ) ≤ K·rows, which is what makes small K fast; so the matrix is stored by
//! columns. To run in parallel over rows without write conflicts it is split into blocks of
//! consecutive rows, each block stored by columns (a blocked CSC): a thread takes a block,
//! walks its K columns, and accumulates that block's outputs in f64. The result does not
//! depend on the thread count.

use crate::error::{ModelError, Result};
use crate::wavelet::terms::SparseLighting;
use formats::npz::CsrMatrix;
use rayon::prelude::*;

/// Rows per block: a multiple of 3 (an RGB output never straddles two blocks) that fits the
/// local row index in u16 and keeps a block's accumulators in L1.
const BLOCK_ROWS: usize = 3 * 512;

/// One block of rows, by columns.
#[derive(Clone, Debug)]
struct Block {
    rows: usize,
    /// `cols + 1` offsets into `local_rows`/`data`.
    colptr: Vec<u32>,
    local_rows: Vec<u16>,
    data: Vec<f32>,
}

/// A transport matrix laid out for relighting with sparse lighting.
#[derive(Clone, Debug)]
pub struct ColumnBlocks {
    rows: usize,
    cols: usize,
    channels: usize,
    blocks: Vec<Block>,
}

impl ColumnBlocks {
    /// Re-lays a CSR transport whose row `output·channels + c` is channel c of an output
    /// (`channels` 3), or whose single row per output serves all three channels (`channels` 1).
    pub fn from_csr(csr: &CsrMatrix, channels: usize) -> Result<ColumnBlocks> {
        if !(channels == 1 || channels == 3) || !csr.rows.is_multiple_of(channels) {
            return Err(ModelError::RowChannels { rows: csr.rows, channels });
        }
        let blocks = (0..csr.rows.div_ceil(BLOCK_ROWS))
            .into_par_iter()
            .map(|b| {
                let row0 = b * BLOCK_ROWS;
                let rows = BLOCK_ROWS.min(csr.rows - row0);
                let span = csr.indptr[row0]..csr.indptr[row0 + rows];
                // Counting sort of the block's entries by column; rows stay ascending within
                // a column because the rows are visited in order.
                let mut colptr = vec![0u32; csr.cols + 1];
                for &c in &csr.indices[span.clone()] {
                    colptr[c as usize + 1] += 1;
                }
                for c in 0..csr.cols {
                    colptr[c + 1] += colptr[c];
                }
                let mut fill = colptr.clone();
                let mut local_rows = vec![0u16; span.len()];
                let mut data = vec![0.0f32; span.len()];
                for local in 0..rows {
                    let r = row0 + local;
                    for e in csr.indptr[r]..csr.indptr[r + 1] {
                        let slot = &mut fill[csr.indices[e] as usize];
                        local_rows[*slot as usize] = local as u16;
                        data[*slot as usize] = csr.data[e];
                        *slot += 1;
                    }
                }
                Block { rows, colptr, local_rows, data }
            })
            .collect();
        Ok(ColumnBlocks { rows: csr.rows, cols: csr.cols, channels, blocks })
    }

    /// Number of RGB outputs (rows / channels).
    pub fn outputs(&self) -> usize {
        self.rows / self.channels
    }
    pub fn cols(&self) -> usize {
        self.cols
    }
    pub fn nnz(&self) -> usize {
        self.blocks.iter().map(|b| b.data.len()).sum()
    }

    /// ‖T·ⱼ‖ for every column j (for [`crate::wavelet::TermRanking::Transport`]).
    pub fn column_norms(&self) -> Vec<f64> {
        let mut energy = vec![0.0f64; self.cols];
        for b in &self.blocks {
            for (j, e) in energy.iter_mut().enumerate() {
                let span = b.colptr[j] as usize..b.colptr[j + 1] as usize;
                *e += b.data[span].iter().map(|&v| (v as f64).powi(2)).sum::<f64>();
            }
        }
        energy.into_iter().map(f64::sqrt).collect()
    }

    /// B = T̂·L̂ into `out` (one RGB value per output), in parallel over row blocks in the
    /// current rayon pool. Cost Σⱼ nnz(T̂·ⱼ) over the kept terms j.
    pub fn relight(&self, lighting: &SparseLighting, out: &mut [[f32; 3]]) -> Result<()> {
        if out.len() != self.outputs() {
            return Err(ModelError::OutputLength { found: out.len(), expected: self.outputs() });
        }
        if let Some(&j) = lighting.indices.iter().find(|&&j| j as usize >= self.cols) {
            return Err(ModelError::LightingTerm { term: j, cols: self.cols });
        }
        let per_block = BLOCK_ROWS / self.channels;
        let channels = self.channels;
        out.par_chunks_mut(per_block).zip(&self.blocks).for_each(|(out, block)| {
            let mut acc = vec![[0.0f64; 3]; block.rows / channels];
            for (&j, light) in lighting.indices.iter().zip(&lighting.values) {
                let span = block.colptr[j as usize] as usize..block.colptr[j as usize + 1] as usize;
                let entries = block.local_rows[span.clone()].iter().zip(&block.data[span]);
                if channels == 3 {
                    for (&local, &t) in entries {
                        let (o, c) = (local as usize / 3, local as usize % 3);
                        acc[o][c] += t as f64 * light[c] as f64;
                    }
                } else {
                    for (&local, &t) in entries {
                        let a = &mut acc[local as usize];
                        for c in 0..3 {
                            a[c] += t as f64 * light[c] as f64;
                        }
                    }
                }
            }
            for (o, a) in out.iter_mut().zip(&acc) {
                *o = [a[0] as f32, a[1] as f32, a[2] as f32];
            }
        });
        Ok(())
    }
}
