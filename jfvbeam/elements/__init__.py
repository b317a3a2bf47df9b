"""Element kernels: pure functions of one element, vmapped by :mod:`jfvbeam.assembly`."""
