within Misplaced;
model Other
end Other;
model Extra
end Extra;
