"""Datasets: recipes, the parallel generator, dataset cards and the PyTorch readers."""
