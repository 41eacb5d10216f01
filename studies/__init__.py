"""Studies: the paper's figures, the reproduction table, the holder study and the variant studies."""
