//! Per-thread spare buffers: a buffer a file's reading grew is handed to the next file read on
//! the same thread, instead of being freed and grown (and zeroed) again from empty. The
//! reader runs one episode per worker thread at a time, so a thread needs one of each.
//!
//! Used for whole-file reads (`table`), decompressed pages (`pages`) and decoded levels
//! (`leaf_columns`).

use std::cell::Cell;
use std::thread::LocalKey;

/// This thread's spare value, or a new one (also during thread teardown).
pub(crate) fn take<T: Default>(spare: &'static LocalKey<Cell<T>>) -> T {
    spare.try_with(Cell::take).unwrap_or_default()
}

/// Keeps `value` as this thread's spare (during thread teardown it is simply dropped).
pub(crate) fn give_back<T>(spare: &'static LocalKey<Cell<T>>, value: T) {
    let _ = spare.try_with(|spare| spare.set(value));
}

/// `work` on this thread's spare value, which is kept again afterwards.
pub(crate) fn with<T: Default, R>(
    spare: &'static LocalKey<Cell<T>>,
    work: impl FnOnce(&mut T) -> R,
) -> R {
    let mut value = take(spare);
    let result = work(&mut value);
    give_back(spare, value);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        static SPARE: Cell<Vec<u8>> = const { Cell::new(Vec::new()) };
    }

    #[test]
    fn the_spare_comes_back_to_its_thread_only() {
        with(&SPARE, |buffer| buffer.resize(100, 7));
        assert_eq!(take(&SPARE).len(), 100);
        // Taken: the next one is new until something is given back.
        assert!(take(&SPARE).is_empty());
        give_back(&SPARE, vec![1; 3]);
        std::thread::spawn(|| assert!(take(&SPARE).is_empty()))
            .join()
            .unwrap();
        assert_eq!(with(&SPARE, |buffer| buffer.len()), 3);
    }
}
