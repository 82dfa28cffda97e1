"""Built-in outer (kinematic) laws, one module each."""
