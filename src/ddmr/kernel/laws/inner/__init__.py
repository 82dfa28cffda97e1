"""Built-in inner (dynamic) laws, one module each."""
