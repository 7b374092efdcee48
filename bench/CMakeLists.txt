# bench: targets are added by the part's owner
