"""Experience and learning-problem specs of roll, shipped as package data."""
