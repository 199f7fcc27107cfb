//! Whether an optional stage takes part (the global grid, compression), and why: decided once
//! in the library, printed as it is by `scene check`, `render` and `bake`.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct Decision<R> {
    pub used: bool,
    pub reason: R,
}

impl<R> Decision<R> {
    pub fn new(used: bool, reason: R) -> Self {
        Decision { used, reason }
    }
}

impl<R: fmt::Display> fmt::Display for Decision<R> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        self.reason.fmt(f)
    }
}
