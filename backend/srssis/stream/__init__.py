"""From a sample to the wire: the 8-bit mapping, display transform, frame code strip and video encoder."""
