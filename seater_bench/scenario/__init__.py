"""What a study is: the scenario schema, loading YAML with file:line:key errors, the frozen RunSpecs a
scenario expands into, and the metric registry. Imports no other layer."""
