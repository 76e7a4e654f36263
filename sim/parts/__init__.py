"""Parts of the emulator: geometry as MuJoCo primitives, mass properties, and part catalogues."""
