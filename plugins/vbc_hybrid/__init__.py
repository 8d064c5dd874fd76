"""vbc_hybrid: motion and light from the same frames (an arm with a blinking LED on it)."""
