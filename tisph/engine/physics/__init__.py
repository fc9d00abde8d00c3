"""One module per physical effect; each provides small named Taichi units."""
