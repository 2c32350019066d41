"""Monte Carlo models: excluded volume (Eqs. 1-4) and throw-bounce-tangle (Eqs. 5-9)."""
