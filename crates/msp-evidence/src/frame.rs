//! Frames of discernment Θ: a finite set of mutually exclusive hypotheses.
//!
//! A [`Frame`] is only a size (1 to 64 elements, indexed from 0); a [`NamedFrame`] adds names,
//! for reading and writing sets by name.

use serde::{Deserialize, Serialize};

use crate::error::{EvidenceError, Result};
use crate::focal::FocalSet;

/// The largest frame: focal sets are 64-bit bitsets.
pub const MAX_FRAME_SIZE: usize = 64;

/// The largest frame for which dense tables of all 2^n subsets are built (8 MiB of `f64`).
///
/// The transform (fast Möbius) combination path and [`MassFunction::to_dense`](crate::MassFunction::to_dense)
/// need one; larger frames are combined pairwise over the focal sets.
pub const MAX_DENSE_SIZE: usize = 20;

/// A frame of discernment Θ of `size` elements, indexed `0..size` (the paper's (46) is the
/// frame of two elements {Finish, Unfinish}).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Serialize, Deserialize)]
#[serde(try_from = "usize", into = "usize")]
pub struct Frame {
    size: u8,
}

impl Frame {
    /// The frame of two elements, such as {Finish, Unfinish} of (46).
    pub const BINARY: Frame = Frame { size: 2 };

    /// A frame of `size` elements, `1 <= size <= 64`.
    pub fn new(size: usize) -> Result<Self> {
        if (1..=MAX_FRAME_SIZE).contains(&size) {
            Ok(Frame { size: size as u8 })
        } else {
            Err(EvidenceError::FrameSize { size })
        }
    }

    /// The number of elements.
    pub const fn size(self) -> usize {
        self.size as usize
    }

    /// The whole frame Θ as a set.
    pub const fn full(self) -> FocalSet {
        if self.size as usize == MAX_FRAME_SIZE {
            FocalSet::from_bits(u64::MAX)
        } else {
            FocalSet::from_bits((1u64 << self.size) - 1)
        }
    }

    /// Whether `set` is a subset of the frame.
    pub const fn contains(self, set: FocalSet) -> bool {
        set.is_subset_of(self.full())
    }

    /// The set `{index}` of this frame.
    pub fn singleton(self, index: usize) -> Result<FocalSet> {
        if index < self.size() {
            FocalSet::singleton(index)
        } else {
            Err(EvidenceError::ElementIndex {
                index,
                frame_size: self.size(),
            })
        }
    }

    /// Checks that `set` lies in the frame.
    pub fn check(self, set: FocalSet) -> Result<FocalSet> {
        if self.contains(set) {
            Ok(set)
        } else {
            Err(EvidenceError::SetOutsideFrame {
                set,
                frame_size: self.size(),
            })
        }
    }
}

impl TryFrom<usize> for Frame {
    type Error = EvidenceError;
    fn try_from(size: usize) -> Result<Self> {
        Frame::new(size)
    }
}

impl From<Frame> for usize {
    fn from(frame: Frame) -> usize {
        frame.size()
    }
}

/// A frame whose elements have names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NamedFrame {
    frame: Frame,
    names: Vec<String>,
}

impl NamedFrame {
    /// A frame of the given distinct names (1 to 64 of them), element `i` named `names[i]`.
    pub fn new<I, S>(names: I) -> Result<Self>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let names: Vec<String> = names.into_iter().map(Into::into).collect();
        let frame = Frame::new(names.len())?;
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                return Err(EvidenceError::DuplicateElement { name: name.clone() });
            }
        }
        Ok(NamedFrame { frame, names })
    }

    /// The unnamed frame.
    pub fn frame(&self) -> Frame {
        self.frame
    }

    /// The element names, in index order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The index of the element called `name`.
    pub fn index(&self, name: &str) -> Result<usize> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| EvidenceError::UnknownElement {
                name: name.to_owned(),
            })
    }

    /// The set of the named elements (repeats are harmless).
    pub fn set<S: AsRef<str>>(&self, names: &[S]) -> Result<FocalSet> {
        names.iter().try_fold(FocalSet::EMPTY, |set, name| {
            Ok(set | FocalSet::singleton(self.index(name.as_ref())?)?)
        })
    }

    /// The names of the elements of `set`, in index order (elements outside the frame are left
    /// out).
    pub fn names_of(&self, set: FocalSet) -> Vec<&str> {
        set.elements()
            .filter_map(|i| self.names.get(i).map(String::as_str))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_sizes() {
        assert!(Frame::new(0).is_err());
        assert!(Frame::new(65).is_err());
        assert_eq!(Frame::new(64).unwrap().full().bits(), u64::MAX);
        assert_eq!(Frame::new(3).unwrap().full().bits(), 0b111);
        // A frame's singletons: every index below its size, and none at or beyond it.
        let f = Frame::new(3).unwrap();
        assert_eq!(f.singleton(0).unwrap().bits(), 0b001);
        assert_eq!(f.singleton(2).unwrap().bits(), 0b100);
        assert!(f.singleton(3).is_err() && f.singleton(64).is_err());
        assert_eq!(Frame::BINARY, Frame::new(2).unwrap());
        let f = Frame::new(3).unwrap();
        assert!(f.singleton(3).is_err());
        assert!(f.check(FocalSet::from_bits(0b1000)).is_err());
        let json = serde_json::to_string(&f).unwrap();
        assert_eq!(json, "3");
        assert!(serde_json::from_str::<Frame>("0").is_err());
    }

    #[test]
    fn named_frames() {
        let f = NamedFrame::new(["a", "b", "c"]).unwrap();
        let ac = f.set(&["c", "a"]).unwrap();
        assert_eq!(ac.bits(), 0b101);
        assert_eq!(f.names_of(ac), vec!["a", "c"]);
        assert_eq!(
            f.set(&["z"]),
            Err(EvidenceError::UnknownElement { name: "z".into() })
        );
        assert!(matches!(
            NamedFrame::new(["a", "a"]),
            Err(EvidenceError::DuplicateElement { .. })
        ));
        assert!(NamedFrame::new(Vec::<String>::new()).is_err());
    }
}
