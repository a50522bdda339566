"""Plain-Python references (oracles) of the compiled planners."""
