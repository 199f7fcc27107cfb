//! Animation frames over ranks: round-robin over the frames still to render, so neighbouring
//! (similarly expensive) frames spread. Each rank renders whole frames and writes them itself:
//! frames are distinct files, each written to a temporary name and renamed, so nothing is
//! gathered; rank 0 writes the contact sheet after every rank is done.

use super::Comm;

/// The frames of `todo` this rank renders.
pub fn mine(todo: &[u32], comm: &Comm) -> Vec<u32> {
    share(todo, comm.rank, comm.size)
}

fn share(todo: &[u32], rank: usize, size: usize) -> Vec<u32> {
    todo.iter()
        .copied()
        .skip(rank)
        .step_by(size.max(1))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_frame_goes_to_exactly_one_rank() {
        let todo: Vec<u32> = (3..=26).collect();
        for size in 1..5 {
            let mut all: Vec<u32> = (0..size)
                .flat_map(|r| super::share(&todo, r, size))
                .collect();
            all.sort();
            assert_eq!(all, todo, "{size} ranks");
        }
        assert_eq!(super::share(&todo, 1, 3)[..2], [4, 7]);
    }
}
