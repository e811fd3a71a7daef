"""Plumbing shared by the stages (input checks, atomic files, seeds, the shipped files): not
public API, and importing nothing of the package above it."""
