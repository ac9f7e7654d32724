"""Developer tools.

The offline simulator, scenarios, benchmark, tuner, the paper reproduction and the soak
test. They may import every layer below them.
"""
