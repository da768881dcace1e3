# datasets module (in progress)
