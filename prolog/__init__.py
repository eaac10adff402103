"""The Prolog modules of roll, shipped as package data."""
