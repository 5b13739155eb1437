import { UploadPage } from './UploadPage.js';

new UploadPage(document.querySelector('main.upload')).start();
