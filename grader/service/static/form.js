// The upload page without JavaScript is a plain form; with it, the button says the grading is under way.
// Kept out of the page: the Content-Security-Policy allows scripts of this site's own files only.
document.getElementById("grade-form").addEventListener("submit", function () {
  document.getElementById("submit").disabled = true;
  document.getElementById("waiting").hidden = false;
});
