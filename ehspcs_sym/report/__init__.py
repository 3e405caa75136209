"""Renderings: the report, plots and drawings. They draw what they are handed and compile nothing."""
