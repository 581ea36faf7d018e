# Distance backend plugins are added here, one folder each.
