"""What a person looks at: the cell's frames, its 3D scene and the depth as points, as Foxglove
messages built from what the services know (joint states, the arm model, config/cell.json, the
estimates), never from the emulator's truth. Pure: arrays in, messages out; no transport."""
