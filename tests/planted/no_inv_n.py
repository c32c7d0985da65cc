"""Planted mistake: the gain k_f / N_i written as k_f (the 1/N_i factor dropped)."""
from .paper import PaperFlock


class Simulator(PaperFlock):
    def gain(self, n_i):
        return self.k_f + 0 * n_i   # wrong: should be k_f / n_i
