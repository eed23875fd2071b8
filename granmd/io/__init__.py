"""Files: where everything lives (layout), the H5MD writer, checkpoints, the reader, exports."""
