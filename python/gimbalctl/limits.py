"""Limits on counts a user types, checked before any work starts (larger values are typing
mistakes, and some would allocate without bound)."""

#: Most threads any command or function starts (far more than cores on any machine).
MAX_THREADS = 256
#: Largest seed of a batch or sweep (the core's seeds are 64-bit).
MAX_SEED = 2**64 - 1
