"""Test session set-up.

pytest-xdist runs one worker process per core; OpenBLAS would start a thread per core in each of
them, and its spinning threads then fight over the cores (measured: the field tests took 27 s
instead of 7 s on two cores). One BLAS thread per worker process.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
