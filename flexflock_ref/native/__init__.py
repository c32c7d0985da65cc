"""Native builds: C sources generated from the kernels, compiled once per machine and cached by content."""
