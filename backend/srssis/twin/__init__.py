"""NumPy twins of the client's shaders: the same maths, held to the GLSL by tests."""
