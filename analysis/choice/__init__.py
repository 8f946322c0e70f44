"""Two-alternative choice data: proportions, order bias, Bradley-Terry scale values, report."""
