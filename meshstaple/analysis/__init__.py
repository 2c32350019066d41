"""Analysis of results: what the stored estimates say (the optimum of a design map)."""
