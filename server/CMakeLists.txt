# server: targets are added by the part's owner
