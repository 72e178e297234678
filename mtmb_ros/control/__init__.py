"""Whole-body control: the inverse-dynamics QP on Pinocchio and the QP solvers behind one interface."""
