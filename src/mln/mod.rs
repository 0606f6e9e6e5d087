//! Markov logic engine in Alchemy's file syntax. Knows nothing of sorting.
